"""Checks made before anything is sent, so that a malformed plan fails with a precise message
instead of a MAVSDK result code (MAVSDK refuses the same plans with INVALID_SEQUENCE, CURRENT_INVALID
or MISSION_TYPE_NOT_CONSISTENT). Infinite floats are refused too: ArduPilot answers INVALID_PARAMn,
and MavlinkDirect's JSON cannot carry them at all."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from gcs.mission.items import MissionType, RawItem

INT32 = (-(2**31), 2**31 - 1)
FLOATS = ("param1", "param2", "param3", "param4", "z")


@dataclass(frozen=True, slots=True)
class Problem:
    seq: int | None
    text: str


def plan_problem(mission_type: int, items: Sequence[RawItem]) -> Problem | None:
    """The first thing wrong with ``items`` as a plan of ``mission_type``, or None."""
    for index, item in enumerate(items):
        if item.seq != index:
            return Problem(index, f"item at position {index} has seq {item.seq} (seq must run 0..n-1)")
        if item.mission_type != mission_type:
            return Problem(index, f"item {index} has mission_type {item.mission_type}, expected {mission_type}")
        if not (INT32[0] <= item.x <= INT32[1] and INT32[0] <= item.y <= INT32[1]):
            return Problem(index, f"item {index}: x/y ({item.x}, {item.y}) do not fit int32 (degE7 expected)")
        infinite = [name for name in FLOATS if math.isinf(getattr(item, name))]
        if infinite:
            return Problem(index, f"item {index}: {infinite[0]} is infinite (no autopilot accepts it; NaN means unset)")
    currents = sum(1 for item in items if item.current)
    if mission_type == MissionType.MISSION and items and currents != 1:
        return Problem(None, f"a mission needs exactly one item with current=1, got {currents}")
    return None
