"""The vehicle's stored plans: mission, geofence and rally, each kept and replaced on its own."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

from sitl_mocks.dialect import MISSION_TYPES
from sitl_mocks.flavour import Flavour
from sitl_mocks.items import Item, home_item
from sitl_mocks.spec import VehicleSpec


class PlanStore:
    """Items per mission type, as a download returns them.

    For ArduPilot the mission's seq 0 is home: a download always starts with the vehicle's own home,
    and an uploaded item 0 only fills the slot (AP_Mission reads home from the AHRS, not storage).
    """

    def __init__(self, spec: VehicleSpec, flavour: Flavour) -> None:
        self.flavour = flavour
        self.capacity = {0: spec.mission_capacity, 1: spec.fence_capacity, 2: spec.rally_capacity}
        self.home = home_item(spec.home_lat_deg, spec.home_lon_deg, spec.home_alt_amsl_m)
        self._plans: dict[int, list[Item]] = {t: [] for t in MISSION_TYPES}
        self.current_seq = 1 if flavour.home_at_seq0 else 0
        self.changes = 0  # bumped on every change, so observers can tell plans apart

    def items(self, mission_type: int) -> list[Item]:
        """What a download of ``mission_type`` returns, seq 0..n-1."""
        stored = self._plans[mission_type]
        if mission_type == 0 and self.flavour.home_at_seq0:
            return [self.home, *stored[1:]]
        return list(stored)

    def count(self, mission_type: int) -> int:
        return len(self.items(mission_type))

    def replace_all(self, mission_type: int, items: Sequence[Item]) -> None:
        """Commit a completely received plan (atomic upload)."""
        self._plans[mission_type] = [replace(item, mission_type=mission_type) for item in items]
        if mission_type == 0:
            currents = [item.seq for item in items if item.current]
            self.current_seq = currents[0] if currents else self._first_seq()
        self.changes += 1

    def truncate(self, mission_type: int, count: int) -> None:
        """ArduPilot, at MISSION_COUNT: drop stored items beyond the new count."""
        del self._plans[mission_type][count:]
        self.changes += 1

    def put(self, mission_type: int, item: Item) -> None:
        """ArduPilot, per item: replace or append in place (a failed upload leaves a mix)."""
        plan = self._plans[mission_type]
        if item.seq < len(plan):
            plan[item.seq] = item
        else:
            plan.append(item)
        self.changes += 1

    def clear(self, mission_type: int) -> None:
        types = MISSION_TYPES if mission_type == 255 else (mission_type,)
        for t in types:
            self._plans[t] = []
        if 0 in types:
            self.current_seq = self._first_seq()
        self.changes += 1

    def _first_seq(self) -> int:
        return 1 if self.flavour.home_at_seq0 else 0
