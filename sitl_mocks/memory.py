"""An in-memory GCS end for protocol tests: no sockets, no threads, a clock the test advances."""

from __future__ import annotations

from sitl_mocks.dialect import MAVLink, MAVLinkMessage
from sitl_mocks.faults import FaultyLink
from sitl_mocks.vehicle import MockVehicle

GCS_SYSTEM_ID = 245  # what MAVSDK uses for a ground station
GCS_COMPONENT_ID = 190  # MAV_COMP_ID_MISSIONPLANNER


class MemoryLink:
    """A GCS talking to one or more vehicles over in-memory (optionally faulty) links.

    ``send`` packs a message as the GCS; ``run(duration_s)`` advances the clock in ``step_s`` steps,
    delivering datagrams both ways; every message that reached the GCS is kept in ``received``.
    """

    def __init__(
        self,
        *vehicles: MockVehicle,
        system_id: int = GCS_SYSTEM_ID,
        component_id: int = GCS_COMPONENT_ID,
        step_s: float = 0.01,
    ) -> None:
        self.links = [FaultyLink(v) for v in vehicles]
        self.mav = MAVLink(None, system_id, component_id)
        self.mav.robust_parsing = True
        self.parser = MAVLink(None, system_id, component_id)
        self.parser.robust_parsing = True
        self.step_s = step_s
        self.now_s = 0.0
        self.received: list[MAVLinkMessage] = []

    def send(self, msg: MAVLinkMessage) -> None:
        data = msg.pack(self.mav)
        for link in self.links:  # like MAVSDK: every message to every remote
            link.deliver(data, self.now_s)

    def run(self, duration_s: float) -> list[MAVLinkMessage]:
        """Advance the clock; the messages that arrived meanwhile."""
        start = len(self.received)
        end_s = self.now_s + duration_s
        while self.now_s < end_s - 1e-9:
            self.now_s = min(end_s, self.now_s + self.step_s)
            self._step()
        return self.received[start:]

    def _step(self) -> None:
        for link in self.links:
            for data in link.step(self.now_s):
                self.received.extend(self.parser.parse_buffer(data) or ())

    def of_type(self, kind: str, since: int = 0) -> list[MAVLinkMessage]:
        return [msg for msg in self.received[since:] if msg.get_type() == kind]
