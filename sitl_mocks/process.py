"""Mock vehicles in a spawned child process, so that their work does not share the GIL with the
ground station under test (real vehicles are other machines). Used by the upload benchmark."""

from __future__ import annotations

import multiprocessing
import queue
from collections.abc import Sequence
from multiprocessing.synchronize import Event
from types import TracebackType

from sitl_mocks.runner import MockRunner
from sitl_mocks.spec import UdpLinkSpec, VehicleSpec

Specs = Sequence[tuple[VehicleSpec, UdpLinkSpec]]


class MockProcess:
    def __init__(self, vehicles: Specs, start_timeout_s: float = 20.0) -> None:
        self._specs = list(vehicles)
        self._start_timeout_s = start_timeout_s
        self._context = multiprocessing.get_context("spawn")
        self._stop = self._context.Event()
        self._ready: multiprocessing.Queue[tuple[str, object]] = self._context.Queue()
        self._process = self._context.Process(target=_serve, args=(self._specs, self._stop, self._ready), daemon=True)
        self.ports: dict[int, int] = {}

    def start(self) -> MockProcess:
        self._process.start()
        try:
            status, payload = self._ready.get(timeout=self._start_timeout_s)
        except queue.Empty:
            self.stop()
            raise RuntimeError(f"mock process did not start within {self._start_timeout_s:.0f} s") from None
        if status != "ok":
            self.stop()
            raise OSError(f"mock process failed to start: {payload}")
        assert isinstance(payload, dict)
        self.ports = payload
        return self

    def stop(self, timeout_s: float = 5.0) -> None:
        self._stop.set()
        self._process.join(timeout_s)
        if self._process.is_alive():
            self._process.terminate()
            self._process.join(timeout_s)
        self._ready.close()

    def __enter__(self) -> MockProcess:
        return self.start()

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.stop()


def _serve(specs: Specs, stop: Event, ready: multiprocessing.Queue[tuple[str, object]]) -> None:
    try:
        runner = MockRunner(specs).start()
    except (OSError, ValueError) as err:
        ready.put(("error", str(err)))
        return
    ready.put(("ok", {spec.system_id: runner.port(spec.system_id) for spec, _ in specs}))
    try:
        stop.wait()
    finally:
        runner.stop()
