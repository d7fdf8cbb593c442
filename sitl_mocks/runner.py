"""Mock vehicles on real UDP loopback, all served by one background thread.

    with MockRunner([(VehicleSpec(1, "px4"), UdpLinkSpec(gcs_port=14550))]) as runner:
        ...  # MAVSDK on udpin://0.0.0.0:14550 discovers system 1

State is only touched by the runner thread; tests read it through ``inspect`` (under the lock).
"""

from __future__ import annotations

import logging
import selectors
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from types import TracebackType
from typing import TypeVar

from sitl_mocks.faults import FaultyLink
from sitl_mocks.spec import UdpLinkSpec, VehicleSpec
from sitl_mocks.udp import UdpEndpoint
from sitl_mocks.vehicle import MockVehicle

logger = logging.getLogger(__name__)
T = TypeVar("T")
TICK_S = 0.005


class MockRunner:
    def __init__(
        self,
        vehicles: Sequence[tuple[VehicleSpec, UdpLinkSpec]],
        on_event: Callable[[str], None] | None = None,
    ) -> None:
        ids = [spec.system_id for spec, _ in vehicles]
        if len(set(ids)) != len(ids):
            raise ValueError(f"mock vehicles: system ids must be unique, got {ids}")
        self._specs = list(vehicles)
        self._on_event = on_event
        self._links: dict[int, FaultyLink] = {}
        self._endpoints: dict[int, UdpEndpoint] = {}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> MockRunner:
        """Bind every socket (errors surface here), then serve in the background."""
        try:
            for spec, link in self._specs:
                self._endpoints[spec.system_id] = UdpEndpoint(link)
                self._links[spec.system_id] = FaultyLink(MockVehicle(spec, self._on_event))
        except OSError:
            self._close()
            raise
        self._thread = threading.Thread(target=self._serve, name="sitl-mocks", daemon=True)
        self._thread.start()
        return self

    def stop(self, timeout_s: float = 5.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)
            if self._thread.is_alive():
                logger.warning("mock runner thread did not stop within %.1f s", timeout_s)
        self._close()

    def __enter__(self) -> MockRunner:
        return self.start()

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.stop()

    def port(self, system_id: int) -> int:
        """The UDP port the vehicle with ``system_id`` listens on."""
        return self._endpoints[system_id].port

    def inspect(self, system_id: int, look: Callable[[MockVehicle], T]) -> T:
        """Run ``look`` on a vehicle while the runner thread is kept off it."""
        with self._lock:
            return look(self._links[system_id].vehicle)

    def _serve(self) -> None:
        selector = selectors.DefaultSelector()
        for system_id, endpoint in self._endpoints.items():
            selector.register(endpoint.sock, selectors.EVENT_READ, system_id)
        wait_s = TICK_S
        try:
            while not self._stop.is_set():
                ready = selector.select(wait_s)
                now_s = time.monotonic()
                with self._lock:
                    for key, _ in ready:
                        for data in self._endpoints[key.data].read():
                            self._links[key.data].deliver(data, now_s)
                    self._step_all(now_s)
                    wait_s = next_wait_s(self._links.values(), time.monotonic())
        finally:
            selector.close()

    def _step_all(self, now_s: float) -> None:
        for system_id, link in self._links.items():
            endpoint = self._endpoints[system_id]
            for data in link.step(now_s):
                endpoint.write(data)

    def _close(self) -> None:
        for endpoint in self._endpoints.values():
            endpoint.close()


def next_wait_s(links: Iterable[FaultyLink], now_s: float) -> float:
    """How long the runner may sleep: until its next tick, or until the next delayed datagram falls due if
    that is sooner (a link's ``latency_s`` would otherwise be rounded up to whole ticks)."""
    dues = [t for t in (link.next_due_s() for link in links) if t is not None]
    return max(0.0, min([TICK_S, *(t - now_s for t in dues)]))
