"""The live event stream (server-sent events): the daemon's changes, pushed to every open page.

The daemon calls :meth:`EventHub.notice` on its event loop after each change (``Daemon.subscribe``); each open
stream has a bounded queue, so a slow page never holds the daemon up (it gets a ``resync`` instead of the
notices it missed). Each stream also looks every ``[http] vehicles_interval_s`` for changed vehicle states
and sends ``vehicles`` when they did. Events: ``hello``, ``inputs``, ``prepared``, ``belief``, ``plan``, ``upload``,
``vehicles``, ``resync`` (``docs/web.md``); ``data`` is JSON with ``incident``, ``kind`` and ``sent_unix_s``.
"""

from __future__ import annotations

import asyncio
import json
import time
from collections.abc import AsyncIterator, Callable
from typing import Any

QUEUE_DEPTH = 256
KEEPALIVE_S = 15.0


def sse(kind: str, data: dict[str, Any]) -> bytes:
    """One server-sent event."""
    return f"event: {kind}\ndata: {json.dumps(data, separators=(',', ':'))}\n\n".encode()


class EventHub:
    """Fans the daemon's change notices out to the open streams, per incident (event loop only)."""

    def __init__(self) -> None:
        self._streams: dict[str, set[asyncio.Queue[tuple[str, dict[str, Any]]]]] = {}
        self.last: dict[tuple[str, str], dict[str, Any]] = {}  # the latest notice per (incident, kind)
        self.closing = asyncio.Event()

    def notice(self, incident: str, kind: str, details: dict[str, Any]) -> None:
        data = {"incident": incident, "kind": kind, "sent_unix_s": time.time(), **details}
        self.last[(incident, kind)] = data
        for queue in self._streams.get(incident, ()):
            try:
                queue.put_nowait((kind, data))
            except asyncio.QueueFull:  # a stalled page: tell it to fetch everything again once it reads
                queue.get_nowait()
                queue.put_nowait(("resync", {"incident": incident, "kind": "resync", "sent_unix_s": time.time()}))

    async def stream(
        self, incident: str, hello: dict[str, Any], vehicles: Callable[[], Any], every_s: float
    ) -> AsyncIterator[bytes]:
        """The event stream of one page: ``hello`` first, then the notices, vehicle changes and keep-alives."""
        queue: asyncio.Queue[tuple[str, dict[str, Any]]] = asyncio.Queue(QUEUE_DEPTH)
        self._streams.setdefault(incident, set()).add(queue)
        try:
            yield sse("hello", {"incident": incident, "kind": "hello", "sent_unix_s": time.time(), **hello})
            seen = vehicles()
            quiet_s = 0.0
            while not self.closing.is_set():
                try:
                    kind, data = await asyncio.wait_for(queue.get(), every_s)
                except TimeoutError:
                    now = vehicles()
                    quiet_s += every_s
                    if now != seen:
                        seen = now
                        yield sse("vehicles", {"incident": incident, "kind": "vehicles", "vehicles": now,
                                               "sent_unix_s": time.time()})  # fmt: skip
                        quiet_s = 0.0
                    elif quiet_s >= KEEPALIVE_S:
                        quiet_s = 0.0
                        yield b": keep-alive\n\n"
                    continue
                yield sse(kind, data)
        finally:
            self._streams[incident].discard(queue)
