"""Mission upload as each mock autopilot handles it, on the in-memory link (simulated clock)."""

from __future__ import annotations

import math
from typing import Any

import pytest

from sitl_mocks.dialect import MAVLinkMessage
from sitl_mocks.dialect import mavlink as m
from sitl_mocks.memory import MemoryLink
from sitl_mocks.spec import FaultSpec, VehicleSpec
from sitl_mocks.vehicle import MockVehicle
from tests.sitl_mocks.memory_gcs import NAN, acks, download, item, serve_requests, upload, waypoints


def make(flavour: str, system_id: int = 1, **kw: Any) -> MockVehicle:
    return MockVehicle(VehicleSpec(system_id, flavour, **kw))


def requests_of(link: MemoryLink, kind: str) -> list[int]:
    return [msg.seq for msg in link.of_type(kind)]


@pytest.mark.parametrize(
    ("flavour", "request_kind"), [("px4", "MISSION_REQUEST_INT"), ("ardupilot", "MISSION_REQUEST")]
)
def test_upload_requests_each_item_in_order_with_the_flavours_message(flavour: str, request_kind: str) -> None:
    vehicle = make(flavour)
    link = MemoryLink(vehicle)
    assert upload(link, waypoints(5)) == m.MAV_MISSION_ACCEPTED
    assert requests_of(link, request_kind) == [0, 1, 2, 3, 4]
    other = "MISSION_REQUEST" if request_kind == "MISSION_REQUEST_INT" else "MISSION_REQUEST_INT"
    assert requests_of(link, other) == []


def test_px4_download_returns_the_items_with_int_frames() -> None:
    link = MemoryLink(make("px4"))
    sent = [item(0, frame=m.MAV_FRAME_GLOBAL_RELATIVE_ALT), item(1, frame=m.MAV_FRAME_GLOBAL, z=512.25)]
    assert upload(link, sent) == m.MAV_MISSION_ACCEPTED
    got = download(link)
    assert [g.frame for g in got] == [m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m.MAV_FRAME_GLOBAL_INT]
    assert [(g.x, g.y, g.z, g.command) for g in got] == [(s.x, s.y, s.z, s.command) for s in sent]
    assert [g.current for g in got] == [1, 0]


def test_px4_keeps_what_it_stores_of_a_waypoint_and_drops_the_pass_radius() -> None:
    link = MemoryLink(make("px4"))
    assert upload(link, [item(0, params=(5.0, 3.0, 7.0, -90.0))]) == m.MAV_MISSION_ACCEPTED
    (got,) = download(link)
    assert (got.param1, got.param2, got.param3) == (5.0, 3.0, 0.0)
    assert got.param4 == pytest.approx(270.0)  # yaw wrapped to [0, 360)


def test_ardupilot_reports_home_as_item_0_and_keeps_altitude_in_centimetres() -> None:
    vehicle = make("ardupilot", home_lat_deg=47.0, home_lon_deg=8.0, home_alt_amsl_m=488.123)
    link = MemoryLink(vehicle)
    sent = [item(0, z=0.0), item(1, z=30.004), item(2, z=12.3456)]
    assert upload(link, sent) == m.MAV_MISSION_ACCEPTED
    got = download(link)
    assert len(got) == 3
    assert (got[0].x, got[0].y, got[0].frame) == (470000000, 80000000, m.MAV_FRAME_GLOBAL)
    assert got[0].z == pytest.approx(488.12, abs=1e-4)
    assert [g.z for g in got[1:]] == [pytest.approx(30.0, abs=1e-5), pytest.approx(12.35, abs=1e-5)]
    assert [g.frame for g in got[1:]] == [m.MAV_FRAME_GLOBAL_RELATIVE_ALT] * 2
    assert "Flight plan received" in vehicle.statustexts


def test_empty_ardupilot_mission_downloads_as_home_only() -> None:
    link = MemoryLink(make("ardupilot"))
    assert len(download(link)) == 1


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
def test_count_zero_clears_that_plan_type_only(flavour: str) -> None:
    vehicle = make(flavour)
    link = MemoryLink(vehicle)
    assert upload(link, waypoints(3)) == m.MAV_MISSION_ACCEPTED
    fence = [item(i, command=5001, params=(3.0, 0, 0, 0), mission_type=1) for i in range(3)]
    assert upload(link, fence, mission_type=1) == m.MAV_MISSION_ACCEPTED
    assert upload(link, [], mission_type=0) == m.MAV_MISSION_ACCEPTED
    assert vehicle.store.count(0) == (1 if flavour == "ardupilot" else 0)
    assert vehicle.store.count(1) == 3


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
def test_count_above_capacity_is_no_space_and_keeps_the_old_mission(flavour: str) -> None:
    vehicle = make(flavour, mission_capacity=4, rally_capacity=1)
    link = MemoryLink(vehicle)
    assert upload(link, waypoints(4)) == m.MAV_MISSION_ACCEPTED
    assert upload(link, waypoints(5)) == m.MAV_MISSION_NO_SPACE
    assert vehicle.store.count(0) == 4
    rally = [item(i, command=5100, params=(0, 0, 0, 0), mission_type=2) for i in range(2)]
    assert upload(link, rally, mission_type=2) == m.MAV_MISSION_NO_SPACE


def test_px4_rerequests_every_250_ms_and_gives_up_after_5_s_keeping_the_old_mission() -> None:
    vehicle = make("px4")
    link = MemoryLink(vehicle)
    assert upload(link, waypoints(2)) == m.MAV_MISSION_ACCEPTED
    before = vehicle.store.items(0)
    link.send(m.MAVLink_mission_count_message(1, 1, 3, 0))
    link.run(0.01)
    link.send(waypoints(3)[0])  # item 0 arrives, then the GCS falls silent
    link.run(6.0)
    rerequests = [msg for msg in link.of_type("MISSION_REQUEST_INT") if msg.seq == 1]
    assert 16 <= len(rerequests) <= 22  # every 0.25 s for the 5 s protocol timeout
    assert "Operation timeout" in vehicle.statustexts
    assert not vehicle.receiver.busy
    assert vehicle.store.items(0) == before  # atomic: the old plan survives


def test_ardupilot_rerequests_every_second_and_cancels_after_8_s_leaving_a_mix() -> None:
    vehicle = make("ardupilot")
    link = MemoryLink(vehicle)
    assert upload(link, waypoints(4)) == m.MAV_MISSION_ACCEPTED
    new = [item(i, z=99.0) for i in range(4)]
    link.send(m.MAVLink_mission_count_message(1, 1, 4, 0))
    link.run(0.01)
    link.send(new[0])
    link.run(0.01)
    link.send(new[1])
    start = len(link.received)
    link.run(9.0)
    rerequests = [msg for msg in link.of_type("MISSION_REQUEST", start) if msg.seq == 2]
    assert 7 <= len(rerequests) <= 8
    assert acks(link, start) == [m.MAV_MISSION_OPERATION_CANCELLED]
    assert "Mission upload timeout" in vehicle.statustexts
    zs = [i.z for i in vehicle.store.items(0)[1:]]
    assert zs[0] == pytest.approx(99.0) and zs[1] != pytest.approx(99.0)  # not atomic: new item 1, old item 2..


def test_px4_answers_a_repeated_last_item_after_completion_with_accepted() -> None:
    link = MemoryLink(make("px4"))
    items = waypoints(3)
    assert upload(link, items) == m.MAV_MISSION_ACCEPTED
    start = len(link.received)
    link.send(items[2])  # the GCS missed the final ACK
    link.run(0.05)
    assert acks(link, start) == [m.MAV_MISSION_ACCEPTED]


def test_px4_ignores_an_out_of_order_item_and_asks_again() -> None:
    link = MemoryLink(make("px4"))
    items = waypoints(3)
    link.send(m.MAVLink_mission_count_message(1, 1, 3, 0))
    link.run(0.01)
    link.send(items[1])  # wrong seq
    link.run(0.3)
    assert acks(link) == []
    assert [msg.seq for msg in link.of_type("MISSION_REQUEST_INT")][-1] == 0


def test_ardupilot_answers_an_out_of_order_item_with_invalid_sequence_and_continues() -> None:
    link = MemoryLink(make("ardupilot"))
    items = waypoints(3)
    link.send(m.MAVLink_mission_count_message(1, 1, 3, 0))
    link.run(0.01)
    link.send(items[1])
    link.run(0.05)
    assert acks(link) == [m.MAV_MISSION_INVALID_SEQUENCE]
    start = len(link.received)
    link.send(items[0])
    assert serve_requests(link, items, 1, 0, 5.0) == m.MAV_MISSION_ACCEPTED
    assert len(link.of_type("MISSION_REQUEST", start)) >= 2


@pytest.mark.parametrize(
    ("flavour", "faults", "expected"),
    [
        ("ardupilot", FaultSpec(), m.MAV_MISSION_DENIED),
        ("px4", FaultSpec(), m.MAV_MISSION_ERROR),
        ("px4", FaultSpec(deny_second_uploader=True), m.MAV_MISSION_DENIED),
    ],
)
def test_a_second_uploader_during_a_transfer_is_refused(flavour: str, faults: FaultSpec, expected: int) -> None:
    vehicle = make(flavour, faults=faults)
    first = MemoryLink(vehicle)
    first.send(m.MAVLink_mission_count_message(1, 1, 3, 0))
    first.run(0.02)
    second = MemoryLink(vehicle, system_id=246)  # another GCS on the same vehicle
    second.send(m.MAVLink_mission_count_message(1, 1, 2, 0))
    second.run(0.02)
    replies = second.of_type("MISSION_ACK")
    assert [(r.target_system, r.type) for r in replies] == [(246, expected)]
    assert vehicle.receiver.active is not None and vehicle.receiver.active.partner == (245, 190)


@pytest.mark.parametrize(
    ("flavour", "sent", "expected"),
    [
        ("px4", item(0, frame=m.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT), m.MAV_MISSION_UNSUPPORTED_FRAME),
        ("px4", item(0, frame=m.MAV_FRAME_GLOBAL_TERRAIN_ALT), m.MAV_MISSION_UNSUPPORTED_FRAME),
        ("px4", item(0, command=m.MAV_CMD_DO_CHANGE_SPEED), m.MAV_MISSION_UNSUPPORTED),  # DO_* in a global frame
        ("px4", item(0, command=m.MAV_CMD_NAV_RETURN_TO_LAUNCH), m.MAV_MISSION_UNSUPPORTED),
        ("px4", item(0, frame=m.MAV_FRAME_MISSION), m.MAV_MISSION_UNSUPPORTED),  # a waypoint without position
        ("px4", item(0, command=5001, params=(4.0, 0, 0, 0)), m.MAV_MISSION_ERROR),  # fence vertex in a mission
        ("px4", item(0, frame=m.MAV_FRAME_LOCAL_NED), m.MAV_MISSION_UNSUPPORTED_FRAME),
        ("ardupilot", item(0, params=(NAN, 2.0, 0.0, NAN)), m.MAV_MISSION_INVALID_PARAM1),
        ("ardupilot", item(0, params=(0.0, 2.0, NAN, 0.0)), m.MAV_MISSION_INVALID_PARAM3),
        ("ardupilot", item(0, params=(0.0, 2.0, 0.0, math.inf)), m.MAV_MISSION_INVALID_PARAM4),
        ("ardupilot", item(0, x=910_000_000), m.MAV_MISSION_INVALID_PARAM5_X),
        ("ardupilot", item(0, z=90_000.0), m.MAV_MISSION_INVALID_PARAM7),
        ("ardupilot", item(0, command=31337), m.MAV_MISSION_UNSUPPORTED),
        ("ardupilot", item(0, frame=m.MAV_FRAME_LOCAL_NED), m.MAV_MISSION_UNSUPPORTED_FRAME),
    ],
)
def test_items_the_autopilot_cannot_take_end_the_upload_with_its_result(
    flavour: str, sent: object, expected: int
) -> None:
    vehicle = make(flavour)
    link = MemoryLink(vehicle)
    assert upload(link, [sent]) == expected
    assert not vehicle.receiver.busy


@pytest.mark.parametrize(
    ("flavour", "sent"),
    [
        ("ardupilot", item(0, frame=m.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT)),  # terrain is ArduPilot's
        ("ardupilot", item(0, params=(0.0, 2.0, 0.0, NAN))),  # NaN yaw means "default"
        ("px4", item(0, params=(NAN, 2.0, 0.0, NAN))),  # PX4 has no NaN rule
        ("px4", item(0, command=m.MAV_CMD_DO_CHANGE_SPEED, frame=m.MAV_FRAME_MISSION, params=(1, 5, -1, 0))),
    ],
)
def test_items_the_autopilot_takes(flavour: str, sent: MAVLinkMessage) -> None:
    assert upload(MemoryLink(make(flavour)), [sent]) == m.MAV_MISSION_ACCEPTED


def test_px4_fence_polygon_needs_three_vertices() -> None:
    link = MemoryLink(make("px4"))
    fence = [item(i, command=5001, params=(2.0, 0, 0, 0), mission_type=1) for i in range(2)]
    assert upload(link, fence, mission_type=1) == m.MAV_MISSION_ERROR


def test_mission_fence_and_rally_are_stored_and_downloaded_separately() -> None:
    vehicle = make("px4")
    link = MemoryLink(vehicle)
    mission = waypoints(3)
    fence = [item(i, command=5001, params=(4.0, 0, 0, 0), mission_type=1, z=0.0) for i in range(4)]
    rally = [item(0, command=5100, params=(0, 0, 0, 0), mission_type=2, z=20.0)]
    for plan, kind in ((mission, 0), (fence, 1), (rally, 2)):
        assert upload(link, plan, mission_type=kind) == m.MAV_MISSION_ACCEPTED
    assert [len(download(link, mission_type=k)) for k in (0, 1, 2)] == [3, 4, 1]
    assert [g.command for g in download(link, mission_type=1)] == [5001] * 4
    assert all(g.mission_type == 2 for g in download(link, mission_type=2))


@pytest.mark.parametrize(
    ("flavour", "clear_type", "left"), [("px4", 255, (0, 0, 0)), ("px4", 1, (3, 0, 1)), ("ardupilot", 1, (3, 0, 1))]
)
def test_clear_all_clears_the_named_type_or_all_of_them(flavour: str, clear_type: int, left: tuple[int, ...]) -> None:
    vehicle = make(flavour)
    link = MemoryLink(vehicle)
    mission = waypoints(3)
    fence = [item(i, command=5001, params=(4.0, 0, 0, 0), mission_type=1) for i in range(4)]
    rally = [item(0, command=5100, params=(0, 0, 0, 0), mission_type=2)]
    for plan, kind in ((mission, 0), (fence, 1), (rally, 2)):
        assert upload(link, plan, mission_type=kind) == m.MAV_MISSION_ACCEPTED
    start = len(link.received)
    link.send(m.MAVLink_mission_clear_all_message(1, 1, clear_type))
    link.run(0.05)
    assert acks(link, start) == [m.MAV_MISSION_ACCEPTED]
    assert tuple(vehicle.store.count(k) for k in (0, 1, 2)) == left


def test_ardupilot_does_not_know_clear_all_255() -> None:
    link = MemoryLink(make("ardupilot"))
    link.send(m.MAVLink_mission_clear_all_message(1, 1, 255))
    link.run(0.05)
    assert acks(link) == [m.MAV_MISSION_UNSUPPORTED]
