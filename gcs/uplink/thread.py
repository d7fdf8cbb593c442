"""A ``Fleet`` on an event loop of its own, in a thread of its own: the one way to use the fleet from
code that is not running on that loop.

    with FleetThread(config.fleet, config.uplink) as fleet:           # opens, waits for the vehicles
        results = fleet.call(lambda f: f.upload(missions))            # blocking (``sar-gcs upload``)

    fleet = FleetThread([], options).start(wait_for_vehicles=False)   # the daemon: long-lived
    results = await fleet.run(lambda f: f.upload(missions), timeout_s)  # from the daemon's own loop
    fleet.close(timeout_s)

Operations are coroutines submitted with ``asyncio.run_coroutine_threadsafe``; ``run`` awaits them with
``asyncio.wrap_future``, so MAVSDK traffic and the fleet's bookkeeping never run on the caller's loop.
A caller that gives up (timeout, cancellation) cancels the operation on the fleet's loop.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import logging
import threading
import time
from collections.abc import Callable, Coroutine, Sequence
from types import TracebackType
from typing import Any, TypeVar

from gcs.config.fleet import VehicleConfig
from gcs.config.uplink import UploadOptions
from gcs.uplink.fleet import Fleet

logger = logging.getLogger(__name__)

T = TypeVar("T")
Operation = Callable[[Fleet], Coroutine[Any, Any, T]]
CLOSE_TIMEOUT_S = 10.0


class FleetThread:
    """``Fleet(vehicles, options)`` served by a background thread running one long-lived event loop."""

    def __init__(self, vehicles: Sequence[VehicleConfig], options: UploadOptions, name: str = "fleet-uplink") -> None:
        self.fleet = Fleet(vehicles, options)
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._serve, name=name, daemon=True)

    def start(self, wait_for_vehicles: bool = True) -> FleetThread:
        """Open the fleet on its loop. ``wait_for_vehicles``: as ``async with Fleet``, wait up to
        ``discovery_timeout_s`` for its vehicles and raise when a connection fails; otherwise only
        connect (failures are logged and retried) and return at once."""
        self._thread.start()
        try:
            if wait_for_vehicles:
                self.call(lambda f: f.__aenter__())
            else:
                self.call(lambda f: f.open())
        except BaseException:
            self.close()
            raise
        return self

    def __enter__(self) -> FleetThread:
        return self.start()

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def submit(self, op: Operation[T]) -> concurrent.futures.Future[T]:
        """Start ``op(fleet)`` on the fleet's loop (from any thread)."""
        return asyncio.run_coroutine_threadsafe(op(self.fleet), self._loop)

    def call(self, op: Operation[T], timeout_s: float | None = None) -> T:
        """``op(fleet)`` to completion, blocking this thread (never the fleet's own)."""
        future = self.submit(op)
        try:
            return future.result(timeout_s)
        except BaseException:  # a timeout, or Ctrl-C while waiting: the operation stops too
            future.cancel()
            raise

    async def run(self, op: Operation[T], timeout_s: float) -> T:
        """``op(fleet)`` awaited from another event loop, within ``timeout_s`` (``TimeoutError``)."""
        return await asyncio.wait_for(asyncio.wrap_future(self.submit(op)), timeout_s)

    def close(self, timeout_s: float = CLOSE_TIMEOUT_S) -> None:
        """Cancel what still runs, close the fleet (MAVSDK), stop the loop; within about ``timeout_s``."""
        if not self._thread.is_alive():
            return
        deadline_s = time.monotonic() + timeout_s
        future = asyncio.run_coroutine_threadsafe(self._wind_down(timeout_s / 2), self._loop)
        try:
            future.result(timeout_s)
        except Exception as exc:  # closing goes on regardless
            logger.warning("closing the fleet: %s: %s", type(exc).__name__, exc)
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(max(0.0, deadline_s - time.monotonic()))
        if self._thread.is_alive():
            logger.warning("the fleet's thread did not stop within %.1f s", timeout_s)

    async def _wind_down(self, tasks_timeout_s: float) -> None:
        current = asyncio.current_task()
        others = [t for t in asyncio.all_tasks() if t is not current]
        for task in others:
            task.cancel()
        if others:
            await asyncio.wait(others, timeout=tasks_timeout_s)
        await self.fleet.close()

    def _serve(self) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._loop.run_forever()
        finally:
            self._loop.run_until_complete(self._loop.shutdown_default_executor())
            self._loop.close()
