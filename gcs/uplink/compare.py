"""Is the plan a vehicle reports the plan we sent? Item by item, allowing for how autopilots store items.

Allowed differences, and only these:
- Frame names: GLOBAL(0) = GLOBAL_INT(5), RELATIVE_ALT(3) = RELATIVE_ALT_INT(6), TERRAIN(10) = (11)
  ("synonymous" in common.xml; PX4 answers with the _INT names, ArduPilot with the plain ones).
- Floats travel as float32; z may differ by up to ``Z_TOLERANCE_M`` (ArduPilot keeps centimetres).
- ``current`` is vehicle state, not plan content, and is not compared.
- ArduPilot mission item 0 is the vehicle's home (it replaces whatever was sent there): only its
  presence is checked.
- PX4 does not store some params of NAV items (e.g. a waypoint's pass radius) and keeps yaw angles
  wrapped to [0, 360): ``PX4_STORED_PARAMS`` lists what it keeps (from PX4's
  ``format_mavlink_mission_item``); params it drops are not compared.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass

from gcs.mission.items import MavFrame, RawItem

Z_TOLERANCE_M = 0.006
_FRAME_CLASS: dict[int, int] = {
    int(MavFrame.GLOBAL_INT): int(MavFrame.GLOBAL),
    int(MavFrame.GLOBAL_RELATIVE_ALT_INT): int(MavFrame.GLOBAL_RELATIVE_ALT),
    int(MavFrame.GLOBAL_TERRAIN_ALT_INT): int(MavFrame.GLOBAL_TERRAIN_ALT),
}
# command -> (params kept, params that are angles in degrees), for items in a global frame
PX4_STORED_PARAMS: dict[int, tuple[frozenset[int], frozenset[int]]] = {
    16: (frozenset({1, 2, 4}), frozenset({4})),  # NAV_WAYPOINT: hold, acceptance radius, yaw
    17: (frozenset({3, 4}), frozenset({4})),  # NAV_LOITER_UNLIM: radius, yaw
    19: (frozenset({1, 3}), frozenset()),  # NAV_LOITER_TIME: time, radius (p2/p4 kept as flags)
    21: (frozenset({2, 4}), frozenset({4})),  # NAV_LAND: precision mode, yaw
    22: (frozenset({4}), frozenset({4})),  # NAV_TAKEOFF: yaw
    31: (frozenset({2}), frozenset()),  # NAV_LOITER_TO_ALT: radius
    84: (frozenset({4}), frozenset({4})),  # NAV_VTOL_TAKEOFF
    85: (frozenset({4}), frozenset({4})),  # NAV_VTOL_LAND
    5000: (frozenset(), frozenset()),  # fence return point
    5001: (frozenset({1}), frozenset()),  # polygon vertex (inclusion): vertex count
    5002: (frozenset({1}), frozenset()),  # polygon vertex (exclusion)
    5003: (frozenset({1}), frozenset()),  # circle (inclusion): radius
    5004: (frozenset({1}), frozenset()),  # circle (exclusion)
    5100: (frozenset(), frozenset()),  # rally point
}
ALL_PARAMS = (frozenset({1, 2, 3, 4}), frozenset[int]())


@dataclass(frozen=True, slots=True)
class Mismatch:
    """The first difference found: ``seq`` (None for a count difference), field, sent and received."""

    seq: int | None
    field: str
    sent: object
    received: object

    def __str__(self) -> str:
        where = f"item {self.seq} " if self.seq is not None else ""
        return f"{where}{self.field}: sent {self.sent!r}, vehicle has {self.received!r}"


def compare_plan(
    sent: Sequence[RawItem], received: Sequence[RawItem], autopilot: str, mission_type: int
) -> Mismatch | None:
    """The first difference between what was sent and what the vehicle reports, or None."""
    if len(sent) != len(received):
        return Mismatch(None, "count", len(sent), len(received))
    home_is_item0 = autopilot == "ardupilot" and mission_type == 0
    for want, got in zip(sent, received, strict=True):
        if home_is_item0 and want.seq == 0:
            continue
        diff = compare_item(want, got, autopilot)
        if diff is not None:
            return diff
    return None


def compare_item(want: RawItem, got: RawItem, autopilot: str) -> Mismatch | None:
    checks: list[tuple[str, object, object, bool]] = [
        ("seq", want.seq, got.seq, want.seq == got.seq),
        ("command", want.command, got.command, want.command == got.command),
        ("frame", want.frame, got.frame, _frame_class(want.frame) == _frame_class(got.frame)),
        ("autocontinue", want.autocontinue, got.autocontinue, want.autocontinue == got.autocontinue),
        ("x", want.x, got.x, want.x == got.x),
        ("y", want.y, got.y, want.y == got.y),
        ("z", want.z, got.z, _same_z(want.z, got.z)),
    ]
    for name, a, b, same in checks:
        if not same:
            return Mismatch(want.seq, name, a, b)
    return _compare_params(want, got, autopilot)


def _compare_params(want: RawItem, got: RawItem, autopilot: str) -> Mismatch | None:
    kept, angles = ALL_PARAMS
    if autopilot == "px4" and want.frame != MavFrame.MISSION:
        kept, angles = PX4_STORED_PARAMS.get(want.command, ALL_PARAMS)
    for index in sorted(kept):
        a, b = getattr(want, f"param{index}"), getattr(got, f"param{index}")
        same = _same_angle(a, b) if index in angles else _same_float(a, b)
        if not same:
            return Mismatch(want.seq, f"param{index}", a, b)
    return None


def _frame_class(frame: int) -> int:
    return _FRAME_CLASS.get(frame, frame)


def _f32(value: float) -> float:
    return float(struct.unpack("<f", struct.pack("<f", value))[0])


def _same_float(a: float, b: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return _f32(a) == _f32(b) or math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-6)


def _same_z(a: float, b: float) -> bool:
    if not (math.isfinite(a) and math.isfinite(b)):
        return _same_float(a, b)
    return abs(a - b) <= Z_TOLERANCE_M + 1e-6 * abs(a)


def _same_angle(a: float, b: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    delta = (a - b) % 360.0
    return min(delta, 360.0 - delta) <= 1e-3
