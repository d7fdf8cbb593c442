"""A daemon on its own event loop in a background thread: for tests, benchmarks and the demo."""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Sequence
from typing import Protocol

from gcs.service.daemon import Daemon, ServiceStartError


class Companion(Protocol):
    """Something served on the daemon's loop beside it (the live map): started after the daemon, stopped before."""

    async def start(self, daemon: Daemon) -> None: ...

    async def stop(self) -> None: ...


class RunningDaemon:
    """A daemon on its own event loop in a background thread (tests, benchmarks, embedding), with its
    ``companions`` on the same loop."""

    def __init__(self, daemon: Daemon, timeout_s: float = 30.0, companions: Sequence[Companion] = ()) -> None:
        self.daemon = daemon
        self.companions = tuple(companions)
        self._error: BaseException | None = None
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._main, name=f"daemon-{daemon.cfg.daemon_id}", daemon=True)
        self._thread.start()
        self._ready.wait(timeout_s)
        if self._error is not None:
            raise self._error
        if not daemon.started.is_set():
            raise ServiceStartError(f"daemon did not start within {timeout_s} s")

    def _main(self) -> None:
        async def main() -> None:
            self._loop = asyncio.get_running_loop()
            self._stop = asyncio.Event()
            self._daemon_stop = asyncio.Event()
            task = asyncio.create_task(self.daemon.run(self._daemon_stop))
            while not self.daemon.started.is_set() and not task.done():
                await asyncio.sleep(0.01)
            if task.done():
                task.result()  # a failed startup raises here, before the starter is released
            started: list[Companion] = []
            try:
                for companion in self.companions:
                    await companion.start(self.daemon)
                    started.append(companion)
            except BaseException:
                self._daemon_stop.set()
                await task
                raise
            self._ready.set()
            stopping = asyncio.create_task(self._stop.wait())
            await asyncio.wait([task, stopping], return_when=asyncio.FIRST_COMPLETED)
            stopping.cancel()
            for companion in reversed(started):
                await companion.stop()
            self._daemon_stop.set()
            await task

        try:
            asyncio.run(main())
        except BaseException as exc:  # surfaced to the starter (or to stop())
            self._error = exc
        finally:
            self._ready.set()

    def stop(self, timeout_s: float = 30.0) -> None:
        if self._thread.is_alive():
            self._loop.call_soon_threadsafe(self._stop.set)
            self._thread.join(timeout_s)
        if self._error is not None:
            raise self._error

    def __enter__(self) -> RunningDaemon:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
