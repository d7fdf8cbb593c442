"""A real daemon (Zenoh on loopback, SQLite, the real planner) with the live map served beside it on loopback."""

from __future__ import annotations

import base64
import json
import urllib.error
import urllib.request
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from gcs.config.load import AppConfig
from gcs.service.client import Client, PutItem
from gcs.service.daemon import Daemon
from gcs.service.embedded import RunningDaemon
from gcs.web.server import WebServer
from tests.gcs.uplink_support import free_udp_port
from tests.integration.conftest import daemon_app, endpoint, paper_items, registrations

__all__ = ["paper_items"]  # the session fixture, shared with tests/integration

INCIDENT = "alpha"
ZENOH_DIR = Path(__file__).resolve().parents[2] / "config" / "zenoh"
OPERATOR = ("operator", "change-me-operator")
VIEWER = ("viewer", "change-me-viewer")


@dataclass
class Served:
    running: RunningDaemon
    web: WebServer
    app: AppConfig

    @property
    def daemon(self) -> Daemon:
        return self.running.daemon

    @property
    def url(self) -> str:
        return self.web.url


def http(
    url: str,
    method: str = "GET",
    body: Any = None,
    auth: tuple[str, str] | None = None,
    timeout_s: float = 60.0,
    headers: dict[str, str] | None = None,
) -> tuple[int, dict[str, str], bytes]:
    """One HTTP request with the standard library: ``(status, headers, body)``, error statuses included."""
    data = None if body is None else json.dumps(body).encode()
    hdrs = {"Content-Type": "application/json"} if body is not None else {}
    if auth is not None:
        hdrs["Authorization"] = "Basic " + base64.b64encode(f"{auth[0]}:{auth[1]}".encode()).decode()
    hdrs.update(headers or {})
    request = urllib.request.Request(url, data=data, method=method, headers=hdrs)
    try:
        with urllib.request.urlopen(request, timeout=timeout_s) as r:
            return r.status, {k.lower(): v for k, v in r.headers.items()}, r.read()
    except urllib.error.HTTPError as err:
        return err.code, {k.lower(): v for k, v in err.headers.items()}, err.read()


def get_json(url: str) -> Any:
    status, _, body = http(url)
    assert status == 200, (url, status, body[:300])
    return json.loads(body)


def serve(
    data_dir: Path,
    zenoh_config_file: str = "",
    http_extra: dict[str, Any] | None = None,
    more: dict[str, Any] | None = None,
    **service: Any,
) -> Served:
    """A daemon with the map on a free loopback port; its Zenoh session authenticated when ``zenoh_config_file``;
    ``more``: further config tables."""
    app = daemon_app(
        data_dir,
        (INCIDENT,),
        listen=endpoint(),
        zenoh_config_file=zenoh_config_file,
        more={"http": {"listen": "127.0.0.1:0", **(http_extra or {})}, **(more or {})},
        **service,
    )
    web = WebServer(app.http)
    return Served(RunningDaemon(Daemon(app), companions=[web]), web, app)


def acl_config(directory: Path) -> str:
    """The shipped Zenoh ACL example with its credentials path made absolute (tests run from anywhere)."""
    text = (ZENOH_DIR / "command-post.json5").read_text()
    config = directory / "command-post.json5"
    config.write_text(text.replace('"config/zenoh/credentials.example.txt"', f'"{ZENOH_DIR}/credentials.example.txt"'))
    return str(config)


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Served]:
    """The map beside a daemon on the shipped Zenoh ACL example: the page's logins and operators are its."""
    tmp = tmp_path_factory.mktemp("web")
    s = serve(tmp / "data", zenoh_config_file=acl_config(tmp))
    yield s
    s.running.stop()


@pytest.fixture(scope="module")
def paper_inputs(paper_items: list[PutItem]) -> list[PutItem]:
    """The paper scenario's inputs with vehicles on a UDP port nothing answers on (no upload needed)."""
    return registrations(paper_items, free_udp_port())


@pytest.fixture(scope="module")
def client_of() -> Iterator[Callable[[Served], Client]]:
    clients: list[Client] = []

    def make(s: Served) -> Client:
        login = str(ZENOH_DIR / "client-operator.json5") if s.app.zenoh.config_file else None
        c = Client.open(s.app.client, INCIDENT, zenoh_config_file=login)
        c.wait_for_daemon(10.0)
        clients.append(c)
        return c

    yield make
    for c in clients:
        c.close()
