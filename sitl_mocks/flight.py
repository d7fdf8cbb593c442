"""The mock's flight model: a multicopter flying its stored mission in 3-D, in simulated time.

Only what a ground station observes is modelled, kinematically (no dynamics, wind or attitude):

- The vehicle stands at home, disarmed, at 0 m above home. Once armed *and* in a flying mode (the
  mission, LAND or RTL) it leaves the ground; the order of the two does not matter.
- Positional items are flown in a straight line: horizontally at the mission speed (DO_CHANGE_SPEED
  p1 0/1 with p2 > 0, else the default speed; p1 2/3 set the climb/descent rate) and vertically at the climb
  or descent rate, both at once (the leg takes the longer of the two times). An item is reached within
  its acceptance radius (NAV_WAYPOINT p2, at least 1 m) horizontally and at its altitude vertically.
  Non-positional items are stepped over at once.
- Altitude frames: relative (3/6) is above home, global (0/5) is AMSL (less home's AMSL altitude);
  terrain frames (10/11) are approximated as relative to home, since the mock has no terrain. An item at
  lat/lon 0/0 means "here".
- NAV_TAKEOFF climbs vertically at the launch point to its altitude. NAV_LAND flies to its position at
  the current altitude, then descends at the descent rate and lands. NAV_RETURN_TO_LAUNCH (and the RTL
  mode) climbs to ``rtl_alt_m`` when lower, flies home and lands. The LAND mode lands where it is. A
  landed vehicle disarms ``disarm_after_land_s`` later (PX4 COM_DISARM_LAND 2 s; ArduPilot about 1 s).
- NAV_LOITER_UNLIM holds for ever, other loiters are reached like waypoints (their times are not flown).
- Battery: ``air_time_s`` counts simulated seconds off the ground; the charge falls linearly from the
  start charge by 100 % per ``endurance_s`` of air time (nothing is drawn on the ground).

``time_scale`` simulated seconds pass per wall-clock second, so tests can fly a survey in moments.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass

from sitl_mocks.dialect import mavlink as m
from sitl_mocks.items import GLOBAL_FRAMES, Item

EARTH_RADIUS_M = 6_371_000.0
MIN_ACCEPTANCE_M = 1.0
_POSITIONAL = frozenset({16, 17, 18, 19, 21, 22, 31, 82})
_AMSL_FRAMES = frozenset({0, 5})
_EPS_S = 1e-9


class Mode(enum.Enum):
    """What the vehicle is doing (the flavour maps it to its custom mode)."""

    IDLE = "idle"  # on the ground / holding position (PX4 AUTO.LOITER, ArduCopter LOITER or the mode it landed in)
    MISSION = "mission"
    LAND = "land"
    RTL = "rtl"


@dataclass(frozen=True, slots=True)
class FlightEvents:
    """What one step of the simulation produced."""

    reached: tuple[int, ...] = ()
    current_changed: bool = False
    landed: bool = False
    took_off: bool = False
    disarmed: bool = False


@dataclass(frozen=True, slots=True)
class Rates:
    """The flight model's figures (from the VehicleSpec)."""

    speed_m_s: float
    climb_m_s: float = 3.0
    descent_m_s: float = 1.5
    rtl_alt_m: float = 30.0
    endurance_s: float = 1200.0
    battery_pct: float = 100.0
    disarm_after_land_s: float = 2.0


class FlightSim:
    def __init__(
        self,
        lat_deg: float,
        lon_deg: float,
        default_speed_m_s: float,
        time_scale: float,
        home_alt_amsl_m: float = 0.0,
        rates: Rates | None = None,
    ) -> None:
        self.rates = rates if rates is not None else Rates(default_speed_m_s)
        self.lat_deg, self.lon_deg = lat_deg, lon_deg
        self.alt_m = 0.0  # above home
        self.home = (lat_deg, lon_deg)
        self.home_alt_amsl_m = home_alt_amsl_m
        self.default_speed_m_s = default_speed_m_s
        self.speed_m_s = default_speed_m_s
        self.climb_m_s, self.descent_m_s = self.rates.climb_m_s, self.rates.descent_m_s
        self.time_scale = time_scale
        self.mode = Mode.IDLE
        self.armed = False
        self.in_air = False
        self.landing = False  # descending to land (LAND item or mode, RTL's last stage)
        self.flying = False  # in the mission mode
        self.started = False
        self.finished = False
        self.current_seq = 0
        self.last_reached = -1
        self.air_time_s = 0.0
        self.sim_s = 0.0
        self.velocity_m_s = (0.0, 0.0, 0.0)  # north, east, down
        self._landed_at_s: float | None = None
        self._rtl_stage = 0
        self._rtl_alt_m = 0.0
        self._taking_off = False
        self._takeoff_alt_m = 0.0
        self._last_s: float | None = None

    # --- state -----------------------------------------------------------------------------------
    @property
    def battery_pct(self) -> float:
        return max(0.0, self.rates.battery_pct - 100.0 * self.air_time_s / self.rates.endurance_s)

    @property
    def landed_state(self) -> int:
        """MAV_LANDED_STATE for EXTENDED_SYS_STATE."""
        if not self.in_air:
            return m.MAV_LANDED_STATE_ON_GROUND
        if self.landing:
            return m.MAV_LANDED_STATE_LANDING
        if self.velocity_m_s[2] < 0 and self.alt_m < self._takeoff_alt():
            return m.MAV_LANDED_STATE_TAKEOFF
        return m.MAV_LANDED_STATE_IN_AIR

    def _takeoff_alt(self) -> float:
        return self._takeoff_alt_m if self._taking_off else 0.0

    def state(self, count: int) -> int:
        """MISSION_STATE for MISSION_CURRENT."""
        if count == 0:
            return m.MISSION_STATE_NO_MISSION
        if self.finished:
            return m.MISSION_STATE_COMPLETE
        if self.flying:
            return m.MISSION_STATE_ACTIVE
        return m.MISSION_STATE_PAUSED if self.started else m.MISSION_STATE_NOT_STARTED

    # --- commands --------------------------------------------------------------------------------
    def start(self, first_seq: int, now_s: float) -> None:
        self.mode = Mode.MISSION
        self.flying, self.started, self.finished = True, True, False
        self.current_seq = first_seq
        self.speed_m_s = self.default_speed_m_s
        self.climb_m_s, self.descent_m_s = self.rates.climb_m_s, self.rates.descent_m_s
        self.landing = False
        self._sync(now_s)

    def pause(self) -> None:
        """Hold where it is (in the air: hover; the mission can be resumed)."""
        self.flying = False
        self.landing = False
        self.mode = Mode.IDLE

    def land(self, now_s: float) -> None:
        self.pause()
        self.mode = Mode.LAND
        self._sync(now_s)

    def return_to_launch(self, now_s: float) -> None:
        self.pause()
        self.mode = Mode.RTL
        self._rtl_stage = 0
        self._sync(now_s)

    def set_current(self, seq: int) -> None:
        self.current_seq = seq
        self.finished = False

    def arm(self, now_s: float) -> None:
        self.armed = True
        self._landed_at_s = None
        self._sync(now_s)

    def disarm(self) -> None:
        """Disarm; in the air (a forced disarm) the vehicle drops to the ground."""
        self.armed = False
        self.in_air = self.landing = False
        self.alt_m = 0.0
        self.velocity_m_s = (0.0, 0.0, 0.0)

    def _sync(self, now_s: float) -> None:
        if self._last_s is None:
            self._last_s = now_s

    # --- simulation ------------------------------------------------------------------------------
    def step(self, items: Sequence[Item], now_s: float) -> FlightEvents:
        last, self._last_s = self._last_s, now_s
        if last is None:
            return FlightEvents()
        total_s = max(0.0, now_s - last) * self.time_scale
        before = (self.lat_deg, self.lon_deg, self.alt_m)
        was_in_air = self.in_air
        start_seq = self.current_seq
        reached: list[int] = []
        landed = False
        used_s = 0.0
        while self.armed and total_s - used_s > _EPS_S:
            dt = self._substep(items, total_s - used_s, reached)
            if dt is None:
                break
            if self.in_air or self.alt_m > 0:
                self.air_time_s += dt
            used_s += dt
            if self.in_air and self.alt_m <= 0:
                self.in_air = self.landing = False
                self._landed_at_s = self.sim_s + used_s
                landed = True
            elif not self.in_air and self.alt_m > 0:
                self.in_air = True
        self.sim_s += total_s
        self._velocity(before, total_s)
        disarmed = False
        if self.armed and not self.in_air and self._landed_at_s is not None:
            if self.sim_s - self._landed_at_s >= self.rates.disarm_after_land_s:
                self.armed, disarmed, self._landed_at_s = False, True, None
        if self.flying and self.current_seq >= len(items) and items:
            self.current_seq, self.finished = len(items) - 1, True
        return FlightEvents(
            tuple(reached), self.current_seq != start_seq, landed, self.in_air and not was_in_air, disarmed
        )

    def _substep(self, items: Sequence[Item], budget_s: float, reached: list[int]) -> float | None:
        """Advance by at most ``budget_s``; the time used, or None when there is nothing to do."""
        if self.mode is Mode.LAND:
            return self._descend(budget_s)
        if self.mode is Mode.RTL:
            return self._rtl(budget_s)
        if self.mode is not Mode.MISSION or not self.flying or self.finished:
            return None
        if self.current_seq >= len(items):
            self.finished = True
            return None
        item = items[self.current_seq]
        if item.command == m.MAV_CMD_NAV_LOITER_UNLIM and self.last_reached == item.seq:
            return None  # loiters until told otherwise
        dt = self._fly_item(item, budget_s)
        if dt is None:
            return budget_s  # still on the way
        reached.append(item.seq)
        self.last_reached = item.seq
        if item.command != m.MAV_CMD_NAV_LOITER_UNLIM:
            self.current_seq += 1
            self._rtl_stage = 0
        if self.current_seq >= len(items):
            self.finished = True
        return dt

    def _fly_item(self, item: Item, budget_s: float) -> float | None:
        """Fly towards ``item``; the time it took to reach it, or None while still on the way."""
        command = item.command
        if command == m.MAV_CMD_DO_CHANGE_SPEED:
            self._change_speed(item)
            return 0.0
        if command == m.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            used_s = 0.0
            while self._rtl_stage != 3:
                dt = self._rtl(budget_s - used_s)
                if dt is None:
                    break
                used_s += dt
                if self._rtl_stage != 3 and used_s >= budget_s - _EPS_S:
                    return None
            return used_s
        target = self._target(item)
        if target is None:
            return 0.0
        lat, lon, alt = target
        if command == m.MAV_CMD_NAV_TAKEOFF:
            self._taking_off, self._takeoff_alt_m = True, alt
            dt = self._move_to(self.lat_deg, self.lon_deg, alt, 0.0, budget_s)
            if dt is not None:
                self._taking_off = False
            return dt
        if command == m.MAV_CMD_NAV_LAND:
            if self.landing:
                dt = self._descend(budget_s)
                return dt if not self.landing else None
            dt = self._move_to(lat, lon, self.alt_m, 0.0, budget_s)
            if dt is None:
                return None
            self.landing = True
            rest = self._descend(budget_s - dt)
            return dt + rest if not self.landing else None
        acceptance_m = max(MIN_ACCEPTANCE_M, item.param2 if command == m.MAV_CMD_NAV_WAYPOINT else 0.0)
        return self._move_to(lat, lon, alt, acceptance_m, budget_s)

    def _change_speed(self, item: Item) -> None:
        if item.param2 <= 0:
            if item.param2 == -2:  # default speed
                self.speed_m_s = self.default_speed_m_s
            return
        if int(item.param1) == 2:
            self.climb_m_s = item.param2
        elif int(item.param1) == 3:
            self.descent_m_s = item.param2
        else:
            self.speed_m_s = item.param2

    def _descend(self, budget_s: float) -> float:
        """Descend on the spot at the descent rate; lands at 0 m (``landing`` turns false)."""
        self.landing = self.in_air
        if not self.in_air:
            return budget_s if self.mode is Mode.LAND else 0.0
        dt = min(budget_s, self.alt_m / self.descent_m_s)
        self.alt_m = max(0.0, self.alt_m - dt * self.descent_m_s)
        if self.alt_m <= 0:
            self.landing = False
        return dt

    def _rtl(self, budget_s: float) -> float | None:
        """Climb to the return altitude when lower, fly home, land (stage 3 = landed)."""
        if self._rtl_stage == 0:
            if not self.in_air:
                self._rtl_stage = 3  # already on the ground
                return 0.0
            self._rtl_alt_m = max(self.alt_m, self.rates.rtl_alt_m)
            self._rtl_stage = 1
        if self._rtl_stage == 1:
            dt = self._move_to(self.lat_deg, self.lon_deg, self._rtl_alt_m, 0.0, budget_s)
            if dt is None:
                return budget_s
            self._rtl_stage = 2
            return dt
        if self._rtl_stage == 2:
            dt = self._move_to(*self.home, self.alt_m, 0.0, budget_s)
            if dt is None:
                return budget_s
            self._rtl_stage = 4
            self.landing = True
            return dt
        if self._rtl_stage == 4:
            dt = self._descend(budget_s)
            if not self.landing:
                self._rtl_stage = 3
            return dt
        return None

    def _move_to(self, lat: float, lon: float, alt: float, acceptance_m: float, budget_s: float) -> float | None:
        """Fly towards a 3-D point, horizontally and vertically at once; the time taken, None if not reached."""
        north_m, east_m = self._offset_m(lat, lon)
        distance_m = math.hypot(north_m, east_m)
        dz = alt - self.alt_m
        rate = self.climb_m_s if dz > 0 else self.descent_m_s
        t_h = max(0.0, distance_m - acceptance_m) / self.speed_m_s
        t_v = abs(dz) / rate
        needed_s = max(t_h, t_v)
        if needed_s <= budget_s:
            self.lat_deg, self.lon_deg, self.alt_m = lat, lon, alt
            return needed_s
        if distance_m > 0:
            fraction = min(1.0, budget_s * self.speed_m_s / distance_m)
            self._move(north_m * fraction, east_m * fraction)
        self.alt_m += math.copysign(min(abs(dz), budget_s * rate), dz)
        return None

    def _velocity(self, before: tuple[float, float, float], dt_s: float) -> None:
        if dt_s <= 0:
            return
        lat, lon, alt = before
        north_m = math.radians(self.lat_deg - lat) * EARTH_RADIUS_M
        east_m = math.radians(self.lon_deg - lon) * EARTH_RADIUS_M * math.cos(math.radians(lat))
        self.velocity_m_s = (north_m / dt_s, east_m / dt_s, -(self.alt_m - alt) / dt_s)

    def _target(self, item: Item) -> tuple[float, float, float] | None:
        if item.command not in _POSITIONAL or item.frame not in GLOBAL_FRAMES:
            return None
        alt = item.z - self.home_alt_amsl_m if item.frame in _AMSL_FRAMES else item.z  # terrain: as relative
        if item.x == 0 and item.y == 0:
            return (self.lat_deg, self.lon_deg, alt)  # "here" (e.g. a takeoff without a position)
        return (item.x * 1e-7, item.y * 1e-7, alt)

    def _offset_m(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        north_m = math.radians(lat_deg - self.lat_deg) * EARTH_RADIUS_M
        east_m = math.radians(lon_deg - self.lon_deg) * EARTH_RADIUS_M * math.cos(math.radians(self.lat_deg))
        return north_m, east_m

    def _move(self, north_m: float, east_m: float) -> None:
        self.lat_deg += math.degrees(north_m / EARTH_RADIUS_M)
        self.lon_deg += math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(self.lat_deg))))
