"""A misbehaving link: datagrams dropped, delayed, duplicated or reordered, with seeded draws.

``FaultyPipe`` is one direction; ``FaultyLink`` puts a vehicle behind two of them, and is what both
the in-memory link (tests) and the UDP runner drive. Time is passed in, never read.
"""

from __future__ import annotations

import heapq
import itertools
import random

from sitl_mocks.spec import NO_FAULT, FaultSpec
from sitl_mocks.vehicle import MockVehicle


class FaultyPipe:
    """One direction of a link: ``push`` datagrams in, ``pop_due`` those whose delivery time has come."""

    def __init__(self, loss: float, faults: FaultSpec, rng: random.Random) -> None:
        self.loss, self.faults, self.rng = loss, faults, rng
        self._queue: list[tuple[float, int, bytes]] = []
        self._order = itertools.count()
        self.pushed = 0
        self.dropped = 0

    def push(self, data: bytes, now_s: float, blocked: bool = False) -> None:
        self.pushed += 1
        if blocked:
            self.dropped += 1
            return
        copies = 2 if self._draw(self.faults.duplicate_prob) else 1
        for _ in range(copies):
            if self._draw(self.loss):
                self.dropped += 1
                continue
            delay_s = self.faults.latency_s
            if self._draw(self.faults.reorder_prob):
                delay_s += self.faults.reorder_delay_s
            heapq.heappush(self._queue, (now_s + delay_s, next(self._order), data))

    def _draw(self, probability: float) -> bool:
        return probability > 0 and self.rng.random() < probability

    def pop_due(self, now_s: float) -> list[bytes]:
        due = []
        while self._queue and self._queue[0][0] <= now_s:
            due.append(heapq.heappop(self._queue)[2])
        return due

    def next_due_s(self) -> float | None:
        return self._queue[0][0] if self._queue else None


class FaultyLink:
    """A vehicle behind a faulty link in both directions."""

    def __init__(self, vehicle: MockVehicle) -> None:
        faults = vehicle.spec.faults
        self.vehicle = vehicle
        self.to_vehicle = FaultyPipe(faults.loss_to_vehicle, faults, random.Random(f"{faults.seed}:up"))
        self.from_vehicle = FaultyPipe(faults.loss_from_vehicle, faults, random.Random(f"{faults.seed}:down"))
        self.telemetry = FaultyPipe(faults.loss_from_vehicle, faults, random.Random(f"{faults.seed}:telemetry"))
        self.blackout_until_s: float | None = None  # set when the blackout fault starts

    def deliver(self, data: bytes, now_s: float) -> None:
        """A datagram from the GCS enters the link (one addressed to another system is dropped at once,
        as the vehicle would drop it: see ``sitl_mocks.addressing``)."""
        if not self.vehicle.wants(data):
            return
        self.to_vehicle.push(data, now_s, self._blacked_out(now_s))

    def step(self, now_s: float) -> list[bytes]:
        """Run the vehicle up to ``now_s``; the datagrams that reach the GCS now."""
        for data in self.to_vehicle.pop_due(now_s):
            self.vehicle.receive(data, now_s)
        self.vehicle.tick(now_s)
        blocked = self._blacked_out(now_s)
        protocol, telemetry = self.vehicle.take_outgoing_split()
        for data in protocol:
            self.from_vehicle.push(data, now_s, blocked)
        for data in telemetry:
            self.telemetry.push(data, now_s, blocked)
        return self.from_vehicle.pop_due(now_s) + self.telemetry.pop_due(now_s)

    def _blacked_out(self, now_s: float) -> bool:
        faults = self.vehicle.spec.faults
        if self.blackout_until_s is None:
            k = faults.blackout_after_items
            if k == NO_FAULT or self.vehicle.receiver.items_received < k:
                return False
            self.blackout_until_s = now_s + faults.blackout_s
            self.vehicle.event(f"link blackout for {faults.blackout_s:.1f} s after {k} items")
        return now_s < self.blackout_until_s

    def next_due_s(self) -> float | None:
        pipes = (self.to_vehicle, self.from_vehicle, self.telemetry)
        times = [t for t in (p.next_due_s() for p in pipes) if t is not None]
        return min(times) if times else None
