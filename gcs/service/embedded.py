"""A daemon on its own event loop in a background thread: for tests, benchmarks and the demo."""

from __future__ import annotations

import asyncio
import threading

from gcs.service.daemon import Daemon, ServiceStartError


class RunningDaemon:
    """A daemon on its own event loop in a background thread (tests, benchmarks, embedding)."""

    def __init__(self, daemon: Daemon, timeout_s: float = 30.0) -> None:
        self.daemon = daemon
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
            task = asyncio.create_task(self.daemon.run(self._stop))
            while not self.daemon.started.is_set() and not task.done():
                await asyncio.sleep(0.01)
            if task.done():
                task.result()  # a failed startup raises here, before the starter is released
            self._ready.set()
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
