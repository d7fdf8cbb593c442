"""Mission-protocol messages as plain values, shared by the protocol machines and their transports.

A ``Msg`` is a MAVLink message name and its fields, named as in common.xml (``seq``, ``mission_type``,
``type`` ...), without ``target_system``/``target_component``: the transport adds the addressing on the
way out and checks it on the way in. MAVSDK's MavlinkDirect plugin carries fields as JSON, where a NaN
float travels as ``null`` (verified with mavsdk 4.1.0: ``null`` is sent as NaN and a received NaN arrives
as ``null``); infinities cannot be carried at all, so ``validate.plan_problem`` refuses them first.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from gcs.mission.items import RawItem

GCS_SYSTEM_ID = 245  # MAVSDK's ground-station identity (ComponentType.GROUND_STATION)
GCS_COMPONENT_ID = 190  # MAV_COMP_ID_MISSIONPLANNER
AUTOPILOT_COMPONENT_ID = 1

# MAV_MISSION_RESULT values the machines act on (common.xml)
MAV_MISSION_ACCEPTED = 0
MAV_MISSION_ERROR = 1
MAV_MISSION_INVALID_SEQUENCE = 13
MAV_MISSION_DENIED = 14
MAV_MISSION_OPERATION_CANCELLED = 15

# MAV_MISSION_RESULT -> the MissionRawResult name MAVSDK reports for it (mission_raw_impl convert_result),
# so that both transfer implementations report the same reasons.
_RESULT_NAMES = {
    0: "SUCCESS",
    1: "PROTOCOL_ERROR",
    2: "UNSUPPORTED",
    3: "UNSUPPORTED",
    4: "TOO_MANY_MISSION_ITEMS",
    13: "INVALID_SEQUENCE",
    14: "DENIED",
    15: "TRANSFER_CANCELLED",
}
_ITEM_FIELDS = ("seq", "frame", "command", "current", "autocontinue", "x", "y", "mission_type")
_FLOAT_FIELDS = ("param1", "param2", "param3", "param4", "z")


def result_name(mav_mission_result: int) -> str:
    """The MissionRawResult name for a MAV_MISSION_RESULT (5..12: the INVALID_* family)."""
    if 5 <= mav_mission_result <= 12:
        return "INVALID_ARGUMENT"
    return _RESULT_NAMES.get(mav_mission_result, "UNKNOWN")


@dataclass(frozen=True, slots=True)
class Msg:
    """One mission-protocol message: ``name`` (e.g. ``MISSION_ITEM_INT``) and its fields."""

    name: str
    fields: Mapping[str, Any] = field(default_factory=dict)

    def int(self, key: str, default: int = 0) -> int:
        value = self.fields.get(key, default)
        return default if value is None else int(value)


@dataclass(frozen=True, slots=True)
class Transfer:
    """How one transfer ended.

    result: a MissionRawResult name (``SUCCESS``, ``TIMEOUT``, ``PROTOCOL_ERROR`` ...), ``GCS_TIMEOUT``
        (the caller's bound ran out) or ``UNCONFIRMED`` (every item was taken but the final MISSION_ACK
        never arrived; only a download can tell).
    items: what a download received. last_item_sent: for an upload, the seq the vehicle was asking for
        when it ended (the item a NACK concerns), None before the first request.
    note: a sentence on how it ended, when there is more to say than the result.
    """

    result: str
    items: tuple[RawItem, ...] = ()
    last_item_sent: int | None = None
    note: str = ""

    @property
    def ok(self) -> bool:
        return self.result == "SUCCESS"


def _json_float(value: float) -> float | None:
    return None if math.isnan(value) else float(value)


def _float(value: Any) -> float:
    return math.nan if value is None else float(value)


def item_fields(item: RawItem) -> dict[str, Any]:
    """MISSION_ITEM_INT fields of ``item`` (NaN as None, as MavlinkDirect's JSON needs)."""
    fields: dict[str, Any] = {name: int(getattr(item, name)) for name in _ITEM_FIELDS}
    fields.update({name: _json_float(getattr(item, name)) for name in _FLOAT_FIELDS})
    return fields


def item_from_fields(fields: Mapping[str, Any]) -> RawItem:
    """The RawItem a received MISSION_ITEM_INT carries (None or NaN floats both read as NaN)."""
    return RawItem(
        seq=int(fields["seq"]),
        frame=int(fields["frame"]),
        command=int(fields["command"]),
        current=int(fields["current"]),
        autocontinue=int(fields["autocontinue"]),
        param1=_float(fields["param1"]),
        param2=_float(fields["param2"]),
        param3=_float(fields["param3"]),
        param4=_float(fields["param4"]),
        x=int(fields["x"]),
        y=int(fields["y"]),
        z=_float(fields["z"]),
        mission_type=int(fields.get("mission_type", 0)),
    )
