"""Raw MAVLink mission items as plain values: the hand-off between mission conversion and upload.

Mirrors MISSION_ITEM_INT (common.xml): ``x``/``y`` are degrees * 1e7 for global frames (int32), ``z`` is
metres in the frame's altitude kind. Constants are named after their MAVLink enums so code never carries
magic numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum


class MavFrame(IntEnum):
    GLOBAL = 0
    MISSION = 2
    GLOBAL_RELATIVE_ALT = 3
    GLOBAL_INT = 5
    GLOBAL_RELATIVE_ALT_INT = 6
    GLOBAL_TERRAIN_ALT = 10
    GLOBAL_TERRAIN_ALT_INT = 11


class MavCmd(IntEnum):
    NAV_WAYPOINT = 16
    NAV_LOITER_UNLIM = 17
    NAV_RETURN_TO_LAUNCH = 20
    NAV_LAND = 21
    NAV_TAKEOFF = 22
    DO_CHANGE_SPEED = 178
    DO_SET_CAM_TRIGG_DIST = 206
    NAV_FENCE_RETURN_POINT = 5000
    NAV_FENCE_POLYGON_VERTEX_INCLUSION = 5001
    NAV_FENCE_POLYGON_VERTEX_EXCLUSION = 5002
    NAV_FENCE_CIRCLE_INCLUSION = 5003
    NAV_FENCE_CIRCLE_EXCLUSION = 5004
    NAV_RALLY_POINT = 5100


class MissionType(IntEnum):
    MISSION = 0
    FENCE = 1
    RALLY = 2
    ALL = 255


class Autopilot(IntEnum):
    """MAV_AUTOPILOT values of the flavours we support."""

    ARDUPILOTMEGA = 3
    PX4 = 12


@dataclass(frozen=True, slots=True)
class RawItem:
    """One MISSION_ITEM_INT, as sent and as compared after download."""

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float
    mission_type: int = MissionType.MISSION


@dataclass(frozen=True, slots=True)
class VehicleMission:
    """Everything uploaded to one vehicle: mission, geofence and rally items (each with contiguous seq)."""

    uav_id: str
    mission: tuple[RawItem, ...]
    fence: tuple[RawItem, ...] = ()
    rally: tuple[RawItem, ...] = ()
