"""The ``[zenoh]`` (the daemon's session) and ``[client]`` (``sar-gcs put`` / ``request``) sections."""

from __future__ import annotations

from dataclasses import dataclass

from gcs.config.reader import TableReader, check_identifier, positive

ZENOH_MODES = ("router", "peer", "client")


@dataclass(frozen=True, slots=True)
class ZenohConfig:
    """How a ``sar-gcs`` process opens its Zenoh session (the daemon; see :class:`ClientConfig` for clients).

    config_file: optional Zenoh JSON5 file loaded first (authentication, access control, TLS, tuning);
        ``mode``, ``listen``, ``connect`` and the scouting switches are then applied over it.
    """

    mode: str
    listen: tuple[str, ...]
    connect: tuple[str, ...]
    multicast_scouting: bool
    gossip_scouting: bool
    config_file: str


@dataclass(frozen=True, slots=True)
class ClientConfig:
    """Defaults of ``sar-gcs request`` and ``sar-gcs put`` (Zenoh client sessions)."""

    connect: tuple[str, ...]
    config_file: str
    incident: str
    timeout_s: float
    ack_timeout_s: float


def parse_zenoh(z: TableReader) -> ZenohConfig:
    return ZenohConfig(
        mode=z.text("mode", ZENOH_MODES),
        listen=z.strings("listen"),
        connect=z.strings("connect"),
        multicast_scouting=z.flag("multicast_scouting"),
        gossip_scouting=z.flag("gossip_scouting"),
        config_file=z.text("config_file"),
    )


def parse_client(c: TableReader) -> ClientConfig:
    return ClientConfig(
        connect=c.strings("connect"),
        config_file=c.text("config_file"),
        incident=check_identifier(c.text("incident"), c.key("incident")),
        timeout_s=c.number("timeout_s", "s", positive, "> 0"),
        ack_timeout_s=c.number("ack_timeout_s", "s", positive, "> 0"),
    )
