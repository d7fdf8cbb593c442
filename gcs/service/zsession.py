"""Zenoh session configuration for the daemon and for clients, from the ``[zenoh]`` / ``[client]`` sections.

An optional Zenoh JSON5 file (``config_file``) is loaded first; it is where authentication (``transport/auth``:
user/password or TLS certificates) and access control (``access_control``) live, see ``config/zenoh/``. The
TOML keys (mode, endpoints, scouting switches) are applied over it. Multicast and gossip scouting are off
unless switched on, so a daemon never joins a stranger's network by accident.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Sequence
from pathlib import Path

import zenoh

from gcs.config.network import ClientConfig, ZenohConfig
from gcs.errors import ConfigError

logger = logging.getLogger(__name__)
_LOG_INITIALISED = False


def init_zenoh_logging() -> None:
    """Route Zenoh's own (Rust) logging from ``RUST_LOG``, errors only otherwise; once per process."""
    global _LOG_INITIALISED
    if not _LOG_INITIALISED:
        zenoh.init_log_from_env_or("error")
        _LOG_INITIALISED = True


def _base(config_file: str, key: str) -> zenoh.Config:
    if not config_file:
        return zenoh.Config()
    path = Path(config_file)
    if not path.is_file():
        raise ConfigError(key, f"Zenoh config file {config_file!r} does not exist")
    try:
        return zenoh.Config.from_file(str(path))
    except zenoh.ZError as err:
        raise ConfigError(key, f"Zenoh config file {config_file!r} is invalid: {err}") from None


def _apply(
    cfg: zenoh.Config, mode: str, listen: Sequence[str], connect: Sequence[str], multicast: bool, gossip: bool
) -> zenoh.Config:
    cfg.insert_json5("mode", json.dumps(mode))
    cfg.insert_json5("listen/endpoints", json.dumps(list(listen)))
    cfg.insert_json5("connect/endpoints", json.dumps(list(connect)))
    cfg.insert_json5("scouting/multicast/enabled", json.dumps(multicast))
    cfg.insert_json5("scouting/gossip/enabled", json.dumps(gossip))
    return cfg


def daemon_session_config(z: ZenohConfig) -> zenoh.Config:
    cfg = _base(z.config_file, "zenoh.config_file")
    return _apply(cfg, z.mode, z.listen, z.connect, z.multicast_scouting, z.gossip_scouting)


def client_session_config(
    c: ClientConfig, connect: Sequence[str] | None = None, config_file: str | None = None
) -> zenoh.Config:
    """A client-mode session to ``connect`` (default ``client.connect``), scouting off."""
    cfg = _base(c.config_file if config_file is None else config_file, "client.config_file")
    return _apply(cfg, "client", (), c.connect if connect is None else connect, False, False)


def open_session(cfg: zenoh.Config, what: str) -> zenoh.Session:
    """Open a session or raise :class:`ConfigError` naming ``what`` (e.g. unreachable endpoint, refused login)."""
    init_zenoh_logging()
    try:
        return zenoh.open(cfg)
    except zenoh.ZError as err:
        raise ConfigError(what, f"cannot open the Zenoh session: {err}") from None
