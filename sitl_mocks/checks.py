"""Which items each autopilot accepts, as the MAV_MISSION_RESULT it answers (ACCEPTED = 0).

PX4: ``MavlinkMissionManager::parse_mavlink_mission_item`` (frame/command pairing, terrain frames
unsupported) plus the per-type checks in ``handle_mission_item_both``. ArduPilot:
``AP_Mission::mavlink_int_to_mission_cmd`` and ``sanity_check_params`` (NaN/inf, coordinate ranges).
The command lists cover what a survey mission uses; anything else is UNSUPPORTED, as on the autopilots.
"""

from __future__ import annotations

import math

from sitl_mocks.dialect import mavlink as m
from sitl_mocks.items import Item

ACCEPTED = m.MAV_MISSION_ACCEPTED


def _commands(numbers: str) -> frozenset[int]:
    return frozenset(int(n) for n in numbers.split())


FENCE_COMMANDS = frozenset(range(5000, 5005))
RALLY_COMMANDS = frozenset({m.MAV_CMD_NAV_RALLY_POINT})

# PX4: commands taken with a global frame (0/3/5/6) ...
PX4_GLOBAL_COMMANDS = _commands("16 17 19 21 22 31 80 84 85 195 201 212 400 4501") | FENCE_COMMANDS | RALLY_COMMANDS
# ... and the ones taken only with MAV_FRAME_MISSION (2).
PX4_MISSION_FRAME_COMMANDS = _commands(
    "20 80 93 112 114 177 178 179 187 189 196 197 200 201 203 204 205 206 211 212 214 260 400 530 532 534 1000 "
    "1001 2000 2001 2003 2500 2501 3000 42600"
)
PX4_GLOBAL_FRAMES = frozenset({0, 3, 5, 6})

ARDUPILOT_FRAMES = frozenset({0, 2, 3, 5, 6, 10, 11})
ARDUPILOT_COMMANDS = (
    _commands(
        "16 17 18 19 20 21 22 30 31 82 83 84 85 92 93 94 112 113 114 115 177 178 179 181 182 183 184 189 191 195 "
        "197 201 202 203 205 206 207 208 210 211 214 215 217 218 222 223 1000 2000 2001 2500 2501 3000 42600"
    )
    | FENCE_COMMANDS
    | RALLY_COMMANDS
)
# ArduPilot reads x/y/z as a location for these (and range-checks them).
ARDUPILOT_LOCATION_COMMANDS = (
    _commands("16 17 18 19 21 22 30 31 82 84 85 94 179 189 195 201") | FENCE_COMMANDS | RALLY_COMMANDS
)
# ArduPilot allows NaN in these params (1-based) of these commands ("use the default").
ARDUPILOT_NAN_ALLOWED = {16: {4}, 21: {4}, 22: {4}, 84: {4}, 85: {3, 4}}
LOCATION_ALT_MAX_M = 83000.0
_INVALID_PARAM = (
    m.MAV_MISSION_INVALID_PARAM1,
    m.MAV_MISSION_INVALID_PARAM2,
    m.MAV_MISSION_INVALID_PARAM3,
    m.MAV_MISSION_INVALID_PARAM4,
)


def check_px4(item: Item, mission_type: int) -> int:
    if item.frame in PX4_GLOBAL_FRAMES:
        if item.command not in PX4_GLOBAL_COMMANDS:
            return m.MAV_MISSION_UNSUPPORTED
        if item.command in (80, 201) and int(item.param1) not in (m.MAV_ROI_NONE, m.MAV_ROI_LOCATION):
            return m.MAV_MISSION_INVALID_PARAM1
    elif item.frame == m.MAV_FRAME_MISSION:
        if item.command not in PX4_MISSION_FRAME_COMMANDS:
            return m.MAV_MISSION_UNSUPPORTED
    else:
        return m.MAV_MISSION_UNSUPPORTED_FRAME  # terrain (10/11) and local frames
    return _px4_type_check(item, mission_type)


def _px4_type_check(item: Item, mission_type: int) -> int:
    if mission_type == m.MAV_MISSION_TYPE_MISSION and item.command in FENCE_COMMANDS | RALLY_COMMANDS:
        return m.MAV_MISSION_ERROR  # "hardening against wrong client implementations"
    polygon = (m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
    if mission_type == m.MAV_MISSION_TYPE_FENCE and item.command in polygon and int(item.param1 + 0.5) < 3:
        return m.MAV_MISSION_ERROR  # "Fence: too few vertices"
    return ACCEPTED


def check_ardupilot(item: Item, mission_type: int) -> int:
    if item.frame not in ARDUPILOT_FRAMES:
        return m.MAV_MISSION_UNSUPPORTED_FRAME
    if item.command not in ARDUPILOT_COMMANDS or not _ardupilot_type_ok(item.command, mission_type):
        return m.MAV_MISSION_UNSUPPORTED
    params = (item.param1, item.param2, item.param3, item.param4)
    allowed_nan = ARDUPILOT_NAN_ALLOWED.get(item.command, set())
    for index, value in enumerate(params, start=1):
        if math.isinf(value) or (math.isnan(value) and index not in allowed_nan):
            return _INVALID_PARAM[index - 1]
    if item.command in ARDUPILOT_LOCATION_COMMANDS:
        return _ardupilot_location_check(item)
    return ACCEPTED


def _ardupilot_type_ok(command: int, mission_type: int) -> bool:
    if mission_type == m.MAV_MISSION_TYPE_FENCE:
        return command in FENCE_COMMANDS
    if mission_type == m.MAV_MISSION_TYPE_RALLY:
        return command in RALLY_COMMANDS
    return command not in FENCE_COMMANDS | RALLY_COMMANDS


def _ardupilot_location_check(item: Item) -> int:
    if abs(item.x) > 900_000_000:
        return m.MAV_MISSION_INVALID_PARAM5_X
    if abs(item.y) > 1_800_000_000:
        return m.MAV_MISSION_INVALID_PARAM6_Y
    if not math.isfinite(item.z) or abs(item.z) >= LOCATION_ALT_MAX_M:
        return m.MAV_MISSION_INVALID_PARAM7
    return ACCEPTED
