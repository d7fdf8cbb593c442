"""The ``[http]`` section: the live map that ``sar-gcs serve`` serves beside the daemon (``docs/web.md``)."""

from __future__ import annotations

import ipaddress
from dataclasses import dataclass

from gcs.config.reader import TableReader, positive
from gcs.errors import ConfigError

LOOPBACK_NAMES = ("localhost",)


@dataclass(frozen=True, slots=True)
class HttpConfig:
    """listen: ``(host, port)``, ``None`` when the page is off. credentials_file: ``""`` = the Zenoh config's
    usrpwd dictionary. allow_unauthenticated_operator: with no credentials, the buttons work for anyone."""

    listen: tuple[str, int] | None
    credentials_file: str
    allow_unauthenticated_operator: bool
    vehicles_interval_s: float

    @property
    def url(self) -> str:
        if self.listen is None:
            return ""
        host, port = self.listen
        return f"http://{f'[{host}]' if ':' in host else host}:{port}"


def parse_listen(value: str, key: str) -> tuple[str, int] | None:
    """``"host:port"`` (``"[::1]:8080"`` for IPv6) -> ``(host, port)``; ``""`` -> ``None``."""
    if value == "":
        return None
    host, sep, port_text = value.rpartition(":")
    host = host[1:-1] if host.startswith("[") and host.endswith("]") else host
    if not sep or not host or not port_text.isdigit():
        raise ConfigError(key, f'must be "host:port" (e.g. "127.0.0.1:8080") or "", got {value!r}')
    port = int(port_text)
    if not 0 <= port <= 65535:
        raise ConfigError(key, f"port must be in 0..65535 (0: any free port), got {port}")
    return host, port


def is_loopback(host: str) -> bool:
    if host in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def parse_http(h: TableReader) -> HttpConfig:
    listen = parse_listen(h.text("listen"), h.key("listen"))
    open_buttons = h.flag("allow_unauthenticated_operator")
    if open_buttons and listen is not None and not is_loopback(listen[0]):
        raise ConfigError(
            h.key("allow_unauthenticated_operator"),
            f"may be true only with a loopback listen address, got listen {listen[0]!r}",
        )
    return HttpConfig(
        listen=listen,
        credentials_file=h.text("credentials_file"),
        allow_unauthenticated_operator=open_buttons,
        vehicles_interval_s=h.number("vehicles_interval_s", "s", positive, "> 0"),
    )
