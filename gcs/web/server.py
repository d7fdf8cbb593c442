"""uvicorn serving the live map on the daemon's own event loop, beside the daemon (``sar-gcs serve``).

The socket is bound before the server starts, so a taken port fails the start with the address in the message;
the daemon keeps its own signal handling (uvicorn installs none); :meth:`WebServer.stop` closes the event
streams, then the server, within a second or two.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import socket
from collections.abc import Iterator

import uvicorn

from gcs.config.http import HttpConfig
from gcs.errors import GcsError
from gcs.service.daemon import Daemon
from gcs.web.app import VENDOR_STEP, WebState, build_app, missing_vendor_files
from gcs.web.auth import load_operators

logger = logging.getLogger(__name__)


class WebStartError(GcsError):
    """The page cannot be served (address in use, bad credentials file)."""


class _Server(uvicorn.Server):
    @contextlib.contextmanager
    def capture_signals(self) -> Iterator[None]:  # the daemon owns SIGINT/SIGTERM
        yield


def _bind(host: str, port: int) -> socket.socket:
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as err:
        sock.close()
        raise WebStartError(f"cannot serve the map on {host}:{port} ([http] listen): {err}") from None
    sock.listen(128)
    sock.setblocking(False)
    return sock


class WebServer:
    """The page's server for one daemon; ``start`` once the daemon has started, ``stop`` before it stops."""

    def __init__(self, http: HttpConfig) -> None:
        if http.listen is None:
            raise WebStartError("[http] listen is empty: the map is off")
        self.http = http
        self.url = http.url
        self._task: asyncio.Task[None] | None = None

    async def start(self, daemon: Daemon) -> None:
        operators = load_operators(self.http, daemon.app.zenoh)
        self.web = WebState(daemon, operators, self.http.vehicles_interval_s)
        self._unsubscribe = daemon.subscribe(self.web.on_change)
        assert self.http.listen is not None
        sock = _bind(*self.http.listen)
        self.port = int(sock.getsockname()[1])
        self.url = self.http.url.rsplit(":", 1)[0] + f":{self.port}"
        for incident in daemon.incidents.states:  # what is stored already (a restart) is drawn at once
            self.web.on_change(incident, "prepared", {"revision": daemon.incidents.states[incident].revision})
        config = uvicorn.Config(
            build_app(self.web), log_level="warning", access_log=False, lifespan="off", timeout_graceful_shutdown=2
        )
        self._server = _Server(config)
        self._task = asyncio.create_task(self._server.serve(sockets=[sock]))
        while not self._server.started and not self._task.done():
            await asyncio.sleep(0.01)
        if self._task.done():
            self._task.result()
        missing = missing_vendor_files()
        if missing:
            logger.error("web: the map library is missing (%s): run %s", ", ".join(missing), VENDOR_STEP)
        logger.info("web: the map is served on %s", self.url)

    async def stop(self) -> None:
        if self._task is None:
            return
        self._unsubscribe()
        self.web.hub.closing.set()
        self._server.should_exit = True
        await asyncio.wait([self._task], timeout=5.0)
        if not self._task.done():
            self._server.force_exit = True
            self._task.cancel()
