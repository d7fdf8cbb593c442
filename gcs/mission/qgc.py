"""QGroundControl ``.plan`` files of converted missions, and their re-import through MAVSDK's own importer.

The file (``docs/missions.md``; QGC's format: ``fileType: "Plan"``, ``mission`` / ``geoFence`` /
``rallyPoints``) holds each mission item as a ``SimpleItem`` with its MAVLink frame and command, params
``[p1, p2, p3, p4, lat_deg, lon_deg, z]`` (NaN written as ``null``), and ``plannedHomePosition`` as
``[lat, lon, alt_amsl_m]``. For ArduPilot the home item (seq 0) is not written as an item: QGC and
MAVSDK's importer put it back from ``plannedHomePosition`` when the vehicle is an ArduPilot.

:func:`import_with_mavsdk` reads a ``.plan`` text with ``MissionRaw.import_qgroundcontrol_mission_from_string``.
That call needs a ``System`` but no vehicle: a socket-free ``raw://`` connection is fed one HEARTBEAT of the
wanted autopilot flavour (which decides whether the importer inserts the ArduPilot home item), and what
MAVSDK would send is discarded. :func:`verify_plan` compares the imported items with ours (float32, as on
the wire) and raises on any difference.
"""

from __future__ import annotations

import json
import math
import struct
import time
from collections.abc import Sequence
from typing import Any

from gcs.errors import GcsError, MissionError
from gcs.geo.geodetic import e7_to_deg
from gcs.mission.convert import ConvertedMission
from gcs.mission.items import Autopilot, MavCmd, MavFrame, RawItem, VehicleMission

VEHICLE_TYPE_QUADROTOR = 2  # MAV_TYPE_QUADROTOR (the .plan's vehicleType; QGC shows multirotor tools)
ALT_MODE = {MavFrame.GLOBAL_RELATIVE_ALT: 1, MavFrame.GLOBAL_RELATIVE_ALT_INT: 1, MavFrame.GLOBAL: 2,
            MavFrame.GLOBAL_INT: 2, MavFrame.GLOBAL_TERRAIN_ALT: 4, MavFrame.GLOBAL_TERRAIN_ALT_INT: 4}  # fmt: skip
FIRMWARE = {"px4": int(Autopilot.PX4), "ardupilot": int(Autopilot.ARDUPILOTMEGA)}
_NAV = {MavCmd.NAV_WAYPOINT, MavCmd.NAV_TAKEOFF, MavCmd.NAV_LAND}


def _num(value: float) -> float | None:
    return None if math.isnan(value) else float(value)


def _lat_lon(item: RawItem) -> list[float]:
    return [float(e7_to_deg(item.x)), float(e7_to_deg(item.y))]


def _simple_item(index: int, item: RawItem, home_alt_amsl_m: float) -> dict[str, Any]:
    positional = item.frame != MavFrame.MISSION
    x, y = _lat_lon(item) if positional else [float(item.x), float(item.y)]
    out: dict[str, Any] = {
        "type": "SimpleItem",
        "command": item.command,
        "frame": item.frame,
        "params": [_num(item.param1), _num(item.param2), _num(item.param3), _num(item.param4), x, y, item.z],
        "autoContinue": bool(item.autocontinue),
        "doJumpId": index + 1,
    }
    if item.command in _NAV:
        mode = ALT_MODE[MavFrame(item.frame)]
        out["Altitude"] = item.z
        out["AltitudeMode"] = mode
        out["AMSLAltAboveTerrain"] = item.z if mode == 2 else (item.z + home_alt_amsl_m if mode == 1 else None)
    return out


def qgc_plan_document(converted: ConvertedMission) -> dict[str, Any]:
    """The ``.plan`` JSON document of one converted vehicle mission."""
    vm = converted.vehicle_mission
    ardupilot = converted.autopilot == "ardupilot"
    items = vm.mission[1:] if ardupilot else vm.mission
    home = vm.mission[0] if ardupilot else next(it for it in vm.mission if it.command == MavCmd.NAV_TAKEOFF)
    home_lat_lon = _lat_lon(home)
    home_alt = vm.mission[0].z if ardupilot else round(converted.home_alt_amsl_m, 2)
    nav_frames = {it.frame for it in items if it.command == MavCmd.NAV_WAYPOINT}
    global_mode = ALT_MODE[MavFrame(nav_frames.pop())] if len(nav_frames) == 1 else 0
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "sar-gcs",
        "mission": {
            "version": 2,
            "firmwareType": FIRMWARE[converted.autopilot],
            "vehicleType": VEHICLE_TYPE_QUADROTOR,
            "globalPlanAltitudeMode": global_mode,
            "cruiseSpeed": converted.speed_m_s,
            "hoverSpeed": converted.speed_m_s,
            "plannedHomePosition": [*home_lat_lon, home_alt],
            "items": [_simple_item(i, it, home_alt) for i, it in enumerate(items)],
        },
        "geoFence": _geofence(vm.fence),
        "rallyPoints": {"version": 2, "points": [[*_lat_lon(it), it.z] for it in vm.rally]},
    }


def _geofence(fence: Sequence[RawItem]) -> dict[str, Any]:
    polygons: list[dict[str, Any]] = []
    circles: list[dict[str, Any]] = []
    k = 0
    while k < len(fence):
        it = fence[k]
        if it.command in (MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION):
            n = int(it.param1)
            ring = [_lat_lon(v) for v in fence[k : k + n]]
            polygons.append(
                {"polygon": ring, "inclusion": it.command == MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, "version": 1}
            )
            k += n
        else:
            circles.append(
                {
                    "circle": {"center": _lat_lon(it), "radius": it.param1},
                    "inclusion": it.command == MavCmd.NAV_FENCE_CIRCLE_INCLUSION,
                    "version": 1,
                }
            )
            k += 1
    return {"version": 2, "polygons": polygons, "circles": circles}


def qgc_plan_text(converted: ConvertedMission) -> str:
    """The ``.plan`` file content (JSON; NaN as null)."""
    return json.dumps(qgc_plan_document(converted), indent=2, allow_nan=False) + "\n"


def _heartbeat_bytes(autopilot: str) -> bytes:
    from pymavlink.dialects.v20 import common as mavlink

    link = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    msg = link.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, FIRMWARE[autopilot], 0, 0, mavlink.MAV_STATE_STANDBY)
    return bytes(msg.pack(link))


def import_with_mavsdk(plan_text: str, autopilot: str, timeout_s: float = 3.0) -> VehicleMission:
    """Items of a ``.plan`` text as MAVSDK's QGC importer reads them for an ``autopilot`` vehicle.

    Raises :class:`GcsError` when MAVSDK does not come up or rejects the file (its result named).
    """
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.mission_raw.mission_raw import MissionRaw, MissionRawError

    from gcs.mavsdk_log import route_mavsdk_logs

    route_mavsdk_logs()  # MAVSDK's own lines go to logging, not stdout
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        sdk.add_any_connection("raw://")
        sdk.subscribe_raw_bytes_to_be_sent(lambda data: None)  # nobody to send to: drop it
        sdk.pass_received_raw_bytes(_heartbeat_bytes(autopilot))
        system = _wait_for_autopilot(sdk, autopilot, timeout_s)
        mission_raw = MissionRaw(system)
        try:
            data = mission_raw.import_qgroundcontrol_mission_from_string(plan_text)
        except MissionRawError as err:
            raise GcsError(f"MAVSDK rejected the .plan: {err.result.name}") from None
        return VehicleMission(
            "<imported>",
            tuple(_raw(it) for it in data.mission_items),
            tuple(_raw(it) for it in data.geofence_items),
            tuple(_raw(it) for it in data.rally_items),
        )
    finally:
        sdk.destroy()


def _wait_for_autopilot(sdk: Any, autopilot: str, timeout_s: float) -> Any:
    """The fed system, once MAVSDK reports it with the wanted autopilot type.

    A system can be listed before its autopilot type is set (seen under load); importing then would skip the
    ArduPilot home item, so wait for the type itself.
    """
    from mavsdk.autopilot import Autopilot as MavsdkAutopilot

    wanted = MavsdkAutopilot.ARDUPILOT if autopilot == "ardupilot" else MavsdkAutopilot.PX4
    deadline = time.monotonic() + timeout_s
    while True:
        systems = sdk.get_systems()
        if systems and systems[0].autopilot_type() == wanted:
            return systems[0]
        if time.monotonic() > deadline:
            seen = systems[0].autopilot_type().name if systems else "no system"
            raise GcsError(f"MAVSDK did not report a {autopilot} system within {timeout_s} s (got {seen})")
        time.sleep(0.002)


def _raw(item: Any) -> RawItem:
    return RawItem(
        int(item.seq), int(item.frame), int(item.command), int(item.current), int(item.autocontinue),
        float(item.param1), float(item.param2), float(item.param3), float(item.param4),
        int(item.x), int(item.y), float(item.z), int(item.mission_type),
    )  # fmt: skip


def _as_wire(item: RawItem) -> tuple[object, ...]:
    """An item as MISSION_ITEM_INT carries it: float32 params and z; NaN compared as a marker."""
    floats = [item.param1, item.param2, item.param3, item.param4, item.z]
    wire = ["nan" if math.isnan(v) else float(_f32(v)) for v in floats]
    return (item.seq, item.frame, item.command, item.current, item.autocontinue, item.x, item.y,
            item.mission_type, *wire)  # fmt: skip


def _f32(value: float) -> float:
    return float(struct.unpack("<f", struct.pack("<f", value))[0])


def item_differences(ours: Sequence[RawItem], theirs: Sequence[RawItem]) -> list[str]:
    """Human-readable differences between two item lists as sent on the wire (empty when identical)."""
    diffs = [f"{len(ours)} items vs {len(theirs)}"] if len(ours) != len(theirs) else []
    for a, b in zip(ours, theirs, strict=False):
        if _as_wire(a) != _as_wire(b):
            diffs.append(f"seq {a.seq}: {a} != {b}")
    return diffs


def verify_plan(converted: ConvertedMission, plan_text: str) -> None:
    """Re-import ``plan_text`` through MAVSDK and demand exactly our mission, fence and rally items."""
    imported = import_with_mavsdk(plan_text, converted.autopilot)
    vm = converted.vehicle_mission
    for name, ours, theirs in (("mission", vm.mission, imported.mission), ("fence", vm.fence, imported.fence),
                               ("rally", vm.rally, imported.rally)):  # fmt: skip
        diffs = item_differences(ours, theirs)
        if diffs:
            raise MissionError(vm.uav_id, f".plan re-imported by MAVSDK differs in its {name}: {diffs[:3]}")
