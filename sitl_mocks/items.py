"""Mission items as the mocks store them, their wire messages, and how each autopilot stores them.

Real autopilots do not keep items byte for byte: PX4 parses them into its own mission item and writes
them back out on download (``MavlinkMissionManager::format_mavlink_mission_item``), ArduPilot packs them
into ``AP_Mission::Mission_Command`` with the altitude in centimetres. The ``normalise_*`` functions
reproduce the parts of that which a ground station's verification step must cope with.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, replace

from sitl_mocks.dialect import MAVLinkMessage, mavlink

GLOBAL_FRAMES = frozenset({0, 3, 5, 6, 10, 11})
_INT_FRAME = {0: 5, 3: 6, 10: 11}  # PX4 answers in int mode with the _INT frame names
_PLAIN_FRAME = {5: 0, 6: 3, 11: 10}  # ArduPilot answers with the plain ones


@dataclass(frozen=True, slots=True)
class Item:
    """One stored mission item (MISSION_ITEM_INT fields; x/y in degE7 for global frames)."""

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
    mission_type: int = 0


def f32(value: float) -> float:
    """The value as a float32 on the wire would carry it."""
    return float(struct.unpack("<f", struct.pack("<f", value))[0])


def item_from_int_message(msg: MAVLinkMessage) -> Item:
    return Item(
        msg.seq,
        msg.frame,
        msg.command,
        msg.current,
        msg.autocontinue,
        msg.param1,
        msg.param2,
        msg.param3,
        msg.param4,
        msg.x,
        msg.y,
        msg.z,
        msg.mission_type,
    )


def item_from_float_message(msg: MAVLinkMessage) -> Item:
    """MISSION_ITEM (float x/y): degrees for global frames, converted to degE7."""
    scale = 1e7 if msg.frame in GLOBAL_FRAMES else 1.0
    return Item(
        msg.seq,
        msg.frame,
        msg.command,
        msg.current,
        msg.autocontinue,
        msg.param1,
        msg.param2,
        msg.param3,
        msg.param4,
        round(msg.x * scale),
        round(msg.y * scale),
        msg.z,
        msg.mission_type,
    )


def item_message(item: Item, target: tuple[int, int], as_int: bool = True) -> MAVLinkMessage:
    """MISSION_ITEM_INT (or the float MISSION_ITEM when ``as_int`` is false) carrying ``item``."""
    if as_int:
        return mavlink.MAVLink_mission_item_int_message(
            target[0],
            target[1],
            item.seq,
            item.frame,
            item.command,
            item.current,
            item.autocontinue,
            item.param1,
            item.param2,
            item.param3,
            item.param4,
            item.x,
            item.y,
            item.z,
            item.mission_type,
        )
    scale = 1e-7 if item.frame in GLOBAL_FRAMES else 1.0
    return mavlink.MAVLink_mission_item_message(
        target[0],
        target[1],
        item.seq,
        item.frame,
        item.command,
        item.current,
        item.autocontinue,
        item.param1,
        item.param2,
        item.param3,
        item.param4,
        item.x * scale,
        item.y * scale,
        item.z,
        item.mission_type,
    )


def _wrap_deg(angle_deg: float) -> float:
    """PX4 keeps yaw as wrap_2pi(radians(deg)) and reports degrees(...) back: [0, 360), NaN kept."""
    if math.isnan(angle_deg):
        return angle_deg
    return f32(math.degrees(math.radians(angle_deg) % (2 * math.pi)))


def normalise_px4(item: Item) -> Item:
    """What PX4 sends back on download for ``item`` (int mode)."""
    if item.frame == mavlink.MAV_FRAME_MISSION:
        return item
    frame = _INT_FRAME.get(item.frame, item.frame)
    p1, p2, p3, p4 = item.param1, item.param2, item.param3, item.param4
    cmd = item.command
    if cmd == mavlink.MAV_CMD_NAV_WAYPOINT:
        p3, p4 = 0.0, _wrap_deg(p4)  # pass radius is not stored
    elif cmd == mavlink.MAV_CMD_NAV_LOITER_UNLIM:
        p1, p2, p4 = 0.0, 0.0, _wrap_deg(p4)
    elif cmd in (mavlink.MAV_CMD_NAV_TAKEOFF, mavlink.MAV_CMD_NAV_VTOL_TAKEOFF, mavlink.MAV_CMD_NAV_VTOL_LAND):
        p1, p2, p3, p4 = 0.0, 0.0, 0.0, _wrap_deg(p4)
    elif cmd == mavlink.MAV_CMD_NAV_LAND:
        p1, p3, p4 = 0.0, 0.0, _wrap_deg(p4)
    elif cmd in (
        mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
        mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
    ):
        p1, p2, p3, p4 = float(int(p1 + 0.5)), 0.0, 0.0, 0.0
    elif cmd in (mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION):
        p2, p3, p4 = 0.0, 0.0, 0.0
    elif cmd in (mavlink.MAV_CMD_NAV_RALLY_POINT, mavlink.MAV_CMD_NAV_FENCE_RETURN_POINT):
        p1, p2, p3, p4 = 0.0, 0.0, 0.0, 0.0
    return replace(item, frame=frame, param1=p1, param2=p2, param3=p3, param4=p4)


def normalise_ardupilot(item: Item) -> Item:
    """What ArduPilot sends back: altitude in whole centimetres, plain (non-_INT) frame names."""
    z = f32(round(item.z * 100.0) / 100.0) if math.isfinite(item.z) else item.z
    return replace(item, frame=_PLAIN_FRAME.get(item.frame, item.frame), z=z)


def home_item(lat_deg: float, lon_deg: float, alt_amsl_m: float) -> Item:
    """ArduPilot's mission item 0: its home, as a GLOBAL waypoint with the AMSL altitude."""
    return Item(
        0,
        mavlink.MAV_FRAME_GLOBAL,
        mavlink.MAV_CMD_NAV_WAYPOINT,
        0,
        1,
        0.0,
        0.0,
        0.0,
        0.0,
        round(lat_deg * 1e7),
        round(lon_deg * 1e7),
        f32(round(alt_amsl_m * 100.0) / 100.0),
    )
