"""Flying the stored mission in simulated time: the current item, items reached, mission state.

Only what a ground station observes is modelled: the vehicle moves in a straight line towards each
positional item at the mission speed (DO_CHANGE_SPEED or the default), reaches it within its
acceptance radius, and steps over non-positional items at once. Altitude is not simulated.
``time_scale`` simulated seconds pass per wall-clock second, so tests can fly a survey in moments.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from sitl_mocks.dialect import mavlink as m
from sitl_mocks.items import GLOBAL_FRAMES, Item

EARTH_RADIUS_M = 6_371_000.0
MIN_ACCEPTANCE_M = 1.0
_POSITIONAL = frozenset({16, 17, 18, 19, 21, 22, 31, 82})


@dataclass(frozen=True, slots=True)
class FlightEvents:
    """What one step of the simulation produced."""

    reached: tuple[int, ...] = ()
    current_changed: bool = False


class FlightSim:
    def __init__(self, lat_deg: float, lon_deg: float, default_speed_m_s: float, time_scale: float) -> None:
        self.lat_deg, self.lon_deg = lat_deg, lon_deg
        self.home = (lat_deg, lon_deg)
        self.default_speed_m_s = default_speed_m_s
        self.speed_m_s = default_speed_m_s
        self.time_scale = time_scale
        self.flying = False  # in the mission mode
        self.started = False
        self.finished = False
        self.current_seq = 0
        self.last_reached = -1
        self._last_s: float | None = None

    def start(self, first_seq: int, now_s: float) -> None:
        self.flying, self.started, self.finished = True, True, False
        self.current_seq = first_seq
        self.speed_m_s = self.default_speed_m_s
        self._last_s = now_s

    def pause(self) -> None:
        self.flying = False

    def set_current(self, seq: int) -> None:
        self.current_seq = seq
        self.finished = False

    def state(self, count: int) -> int:
        """MISSION_STATE for MISSION_CURRENT."""
        if count == 0:
            return m.MISSION_STATE_NO_MISSION
        if self.finished:
            return m.MISSION_STATE_COMPLETE
        if self.flying:
            return m.MISSION_STATE_ACTIVE
        return m.MISSION_STATE_PAUSED if self.started else m.MISSION_STATE_NOT_STARTED

    def step(self, items: Sequence[Item], now_s: float) -> FlightEvents:
        last, self._last_s = self._last_s, now_s
        if not self.flying or self.finished or last is None:
            return FlightEvents()
        budget_s = max(0.0, now_s - last) * self.time_scale
        reached: list[int] = []
        start_seq = self.current_seq
        while budget_s > 0 and self.current_seq < len(items):
            item = items[self.current_seq]
            budget_s = self._advance(item, budget_s)
            if budget_s < 0:
                break  # still on the way
            reached.append(item.seq)
            self.last_reached = item.seq
            if item.command == m.MAV_CMD_NAV_LOITER_UNLIM:
                break  # loiters until told otherwise
            self.current_seq += 1
        if self.current_seq >= len(items) and items:
            self.current_seq, self.finished = len(items) - 1, True
        return FlightEvents(tuple(reached), self.current_seq != start_seq)

    def _advance(self, item: Item, budget_s: float) -> float:
        """Fly towards ``item``; the time left once it is reached, or -1 while still on the way."""
        if item.command == m.MAV_CMD_DO_CHANGE_SPEED and item.param2 > 0:
            self.speed_m_s = item.param2
        target = self._target(item)
        if target is None:
            return budget_s
        north_m, east_m = self._offset_m(*target)
        distance_m = math.hypot(north_m, east_m)
        acceptance_m = max(MIN_ACCEPTANCE_M, item.param2 if item.command == m.MAV_CMD_NAV_WAYPOINT else 0.0)
        travel_m = budget_s * self.speed_m_s
        if distance_m - acceptance_m <= travel_m:
            self.lat_deg, self.lon_deg = target
            return budget_s - max(0.0, distance_m - acceptance_m) / self.speed_m_s
        fraction = travel_m / distance_m
        self._move(north_m * fraction, east_m * fraction)
        return -1.0

    def _target(self, item: Item) -> tuple[float, float] | None:
        if item.command == m.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return self.home
        if item.command not in _POSITIONAL or item.frame not in GLOBAL_FRAMES:
            return None
        if item.x == 0 and item.y == 0:
            return (self.lat_deg, self.lon_deg)  # "here" (e.g. a takeoff without a position)
        return (item.x * 1e-7, item.y * 1e-7)

    def _offset_m(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        north_m = math.radians(lat_deg - self.lat_deg) * EARTH_RADIUS_M
        east_m = math.radians(lon_deg - self.lon_deg) * EARTH_RADIUS_M * math.cos(math.radians(self.lat_deg))
        return north_m, east_m

    def _move(self, north_m: float, east_m: float) -> None:
        self.lat_deg += math.degrees(north_m / EARTH_RADIUS_M)
        self.lon_deg += math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(self.lat_deg))))
