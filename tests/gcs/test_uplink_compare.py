"""Verification compares what a vehicle reports with what was sent, allowing only documented differences."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from gcs.mission.items import MavCmd, MavFrame, RawItem
from gcs.uplink.compare import compare_plan
from gcs.uplink.validate import plan_problem

WP = RawItem(
    0, MavFrame.GLOBAL_RELATIVE_ALT_INT, MavCmd.NAV_WAYPOINT, 1, 1, 0.0, 2.0, 5.0, math.nan, 473977419, 85455938, 30.0
)


def plan(*items: RawItem) -> tuple[RawItem, ...]:
    return tuple(replace(item, seq=i) for i, item in enumerate(items))


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_identical_plans_match(autopilot: str) -> None:
    sent = plan(WP, replace(WP, current=0, z=31.0))
    assert compare_plan(sent, sent, autopilot, 0) is None


@pytest.mark.parametrize(("sent_frame", "got_frame"), [(3, 6), (6, 3), (0, 5), (5, 0), (10, 11)])
def test_int_and_plain_frame_names_are_the_same_frame(sent_frame: int, got_frame: int) -> None:
    sent = plan(WP, replace(WP, frame=sent_frame))
    got = plan(WP, replace(WP, frame=got_frame))
    assert compare_plan(sent, got, "px4", 0) is None


def test_a_relative_altitude_is_not_an_amsl_altitude() -> None:
    sent = plan(WP, replace(WP, frame=MavFrame.GLOBAL_RELATIVE_ALT))
    got = plan(WP, replace(WP, frame=MavFrame.GLOBAL))
    diff = compare_plan(sent, got, "ardupilot", 0)
    assert diff is not None and (diff.seq, diff.field) == (1, "frame")


def test_centimetre_rounding_passes_but_a_decimetre_does_not() -> None:
    sent = plan(WP, replace(WP, z=30.004))
    assert compare_plan(sent, plan(WP, replace(WP, z=30.0)), "ardupilot", 0) is None
    diff = compare_plan(sent, plan(WP, replace(WP, z=30.1)), "ardupilot", 0)
    assert diff is not None and diff.field == "z" and "item 1" in str(diff)


def test_ardupilot_item_0_is_home_and_not_compared_but_px4_item_0_is() -> None:
    home_reported = replace(WP, frame=MavFrame.GLOBAL, x=1, y=2, z=488.0)
    assert compare_plan(plan(WP, WP), plan(home_reported, WP), "ardupilot", 0) is None
    assert compare_plan(plan(WP, WP), plan(home_reported, WP), "px4", 0) is not None
    fence = replace(WP, command=MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, param1=3.0, mission_type=1)
    assert compare_plan(plan(fence), plan(replace(fence, x=1)), "ardupilot", 1) is not None  # fences have no home


def test_px4_may_drop_the_pass_radius_and_wrap_yaw_but_not_change_the_acceptance_radius() -> None:
    sent = plan(WP, replace(WP, param3=5.0, param4=-90.0))
    assert compare_plan(sent, plan(WP, replace(WP, param3=0.0, param4=270.0)), "px4", 0) is None
    assert compare_plan(sent, plan(WP, replace(WP, param3=0.0, param4=-90.0)), "ardupilot", 0) is not None
    diff = compare_plan(sent, plan(WP, replace(WP, param2=3.0, param3=0.0, param4=270.0)), "px4", 0)
    assert diff is not None and diff.field == "param2"


def test_nan_matches_only_nan_and_float32_rounding_is_equal() -> None:
    assert compare_plan(plan(WP, WP), plan(WP, replace(WP, param4=0.0)), "ardupilot", 0) is not None
    sent = plan(WP, replace(WP, param1=0.1))
    assert compare_plan(sent, plan(WP, replace(WP, param1=0.10000000149011612)), "ardupilot", 0) is None


@pytest.mark.parametrize("field", ["x", "y", "command", "autocontinue"])
def test_positions_and_commands_must_be_exact(field: str) -> None:
    got = replace(WP, **{field: getattr(WP, field) + 1})
    diff = compare_plan(plan(WP), plan(got), "px4", 0)
    assert diff is not None and diff.field == field


def test_current_is_vehicle_state_and_a_missing_item_is_a_count_mismatch() -> None:
    assert compare_plan(plan(WP), plan(replace(WP, current=0)), "px4", 0) is None
    diff = compare_plan(plan(WP, WP), plan(WP), "px4", 0)
    assert diff is not None and (diff.seq, diff.field, diff.sent, diff.received) == (None, "count", 2, 1)


@pytest.mark.parametrize(
    ("items", "kind", "text"),
    [
        ((WP, replace(WP, seq=2, current=0)), 0, "seq 2"),
        ((replace(WP, mission_type=1),), 0, "mission_type 1"),
        ((WP, replace(WP, seq=1)), 0, "exactly one item with current=1, got 2"),
        ((replace(WP, x=2**31),), 0, "int32"),
    ],
)
def test_malformed_plans_are_caught_before_sending(items: tuple[RawItem, ...], kind: int, text: str) -> None:
    problem = plan_problem(kind, items)
    assert problem is not None and text in problem.text


def test_fence_and_rally_need_no_current_item() -> None:
    fence = replace(WP, current=0, mission_type=1, command=MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION)
    assert plan_problem(1, plan(fence, fence, fence)) is None
