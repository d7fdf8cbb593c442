"""What a vehicle reports about itself, through MAVSDK's Telemetry and MissionRaw plugins: where it is, its
battery, its mission progress, its flight mode, armed and in the air.

``TelemetryWatch`` subscribes (once, when the fleet first identifies the system) to position, battery,
flight mode, armed and in-air of the Telemetry plugin (MAVSDK's reading of GLOBAL_POSITION_INT,
SYS_STATUS/BATTERY_STATUS, HEARTBEAT and EXTENDED_SYS_STATE), and to MISSION_CURRENT through the MavlinkDirect
plugin: MAVSDK 4.1's MissionRaw progress reports ``total`` only for missions it transferred itself (0 after
our direct client's uploads), while MISSION_CURRENT carries both ``seq`` and ``total`` (PX4 and ArduPilot fill
``total`` since MAVLink 2's extension). Each callback runs on MAVSDK's receive thread and only stores one
value (a tuple, a number or the message's JSON text), so a reader on any thread sees consistent values
without a lock; ``snapshot`` parses and puts them together.

Rates: the vehicle's own stream rates are kept, except position, which is asked for at ``rate_hz``
(``SET_MESSAGE_INTERVAL``, sent once without waiting): a modest rate leaves the link to the mission
transfers. Building the plugins needs the sync ``System`` the asyncio one wraps (``System._system``, as in
``gcs.uplink.links``).
"""

from __future__ import annotations

import json
import logging
import math
import time
from dataclasses import dataclass
from typing import Any

from mavsdk.asyncio import System
from mavsdk.plugins.mavlink_direct import MavlinkDirect
from mavsdk.plugins.telemetry import Telemetry, TelemetryResult

logger = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class VehicleTelemetry:
    """The latest of each value a vehicle reported (``None``: not reported since the fleet opened).

    position_age_s: seconds since the last position (``None``: none yet).
    battery_fraction: remaining charge in [0, 1].
    mission_current, mission_total: the item it flies (MISSION_CURRENT.seq) and how many the mission holds
        (ArduPilot counts its home, item 0).
    flight_mode: MAVSDK's ``FlightMode`` name in lower case (``mission``, ``hold``, ``land``,
        ``return_to_launch``, ``ready``, ...).
    """

    lat_deg: float | None = None
    lon_deg: float | None = None
    alt_amsl_m: float | None = None
    alt_rel_m: float | None = None
    position_age_s: float | None = None
    battery_fraction: float | None = None
    mission_current: int | None = None
    mission_total: int | None = None
    flight_mode: str | None = None
    armed: bool | None = None
    in_air: bool | None = None


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


class TelemetryWatch:
    """One system's telemetry, kept as it comes (see the module docstring)."""

    def __init__(self, system: System, rate_hz: float) -> None:
        self._position: tuple[float, float, float | None, float | None, float] | None = None
        self.battery_fraction: float | None = None
        self._mission_json: str | None = None  # the last MISSION_CURRENT's fields
        self.flight_mode: str | None = None
        self.armed: bool | None = None
        self.in_air: bool | None = None
        self._telemetry = Telemetry(system._system)
        self._direct = MavlinkDirect(system._system)
        self._telemetry.set_rate_position_async(rate_hz, self._on_rate)
        self._telemetry.subscribe_position(self._on_position)
        self._telemetry.subscribe_battery(self._on_battery)
        self._telemetry.subscribe_flight_mode(self._on_flight_mode)
        self._telemetry.subscribe_armed(self._on_armed)
        self._telemetry.subscribe_in_air(self._on_in_air)
        self._direct.subscribe_message("MISSION_CURRENT", self._on_mission_current)

    # --- MAVSDK's receive thread: one store each, nothing else --------------------------------------
    def _on_position(self, p: Any, _user_data: Any = None) -> None:
        lat, lon = _finite(p.latitude_deg), _finite(p.longitude_deg)
        if lat is not None and lon is not None:
            amsl, rel = _finite(p.absolute_altitude_m), _finite(p.relative_altitude_m)
            self._position = (lat, lon, amsl, rel, time.monotonic())

    def _on_battery(self, b: Any, _user_data: Any = None) -> None:
        pct = _finite(b.remaining_percent)
        self.battery_fraction = None if pct is None or pct < 0 else min(1.0, pct / 100.0)

    def _on_flight_mode(self, mode: Any, _user_data: Any = None) -> None:
        self.flight_mode = str(getattr(mode, "name", mode)).lower()

    def _on_armed(self, armed: Any, _user_data: Any = None) -> None:
        self.armed = bool(armed)

    def _on_in_air(self, in_air: Any, _user_data: Any = None) -> None:
        self.in_air = bool(in_air)

    def _on_mission_current(self, message: Any, _user_data: Any = None) -> None:
        self._mission_json = message.fields_json

    def _on_rate(self, result: Any, _user_data: Any = None) -> None:
        if result != TelemetryResult.SUCCESS:
            logger.info("the vehicle kept its own position rate (set_rate_position: %s)", result)

    # --- any thread ---------------------------------------------------------------------------------
    def snapshot(self, now_s: float | None = None) -> VehicleTelemetry:
        now_s = time.monotonic() if now_s is None else now_s
        position = self._position
        lat = lon = amsl = rel = age = None
        if position is not None:
            lat, lon, amsl, rel, at_s = position
            age = max(0.0, now_s - at_s)
        current, total = _mission_progress(self._mission_json)
        return VehicleTelemetry(
            lat, lon, amsl, rel, age, self.battery_fraction, current, total, self.flight_mode, self.armed, self.in_air
        )


def _mission_progress(fields_json: str | None) -> tuple[int | None, int | None]:
    """MISSION_CURRENT's ``seq`` and ``total`` (``None`` when unknown: no message, or total UINT16_MAX / absent)."""
    if fields_json is None:
        return None, None
    try:
        fields = json.loads(fields_json)
        seq, total = int(fields["seq"]), fields.get("total")
    except (ValueError, KeyError, TypeError):
        return None, None
    return seq, (int(total) if isinstance(total, int) and 0 <= total < 0xFFFF else None)
