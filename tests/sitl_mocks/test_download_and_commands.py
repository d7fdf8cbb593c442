"""Downloads, commands, mission flight and addressing of the mock autopilots (in-memory link)."""

from __future__ import annotations

from typing import Any

import pytest

from sitl_mocks.dialect import mavlink as m
from sitl_mocks.memory import MemoryLink
from sitl_mocks.spec import FaultSpec, VehicleSpec
from sitl_mocks.vehicle import MockVehicle
from tests.sitl_mocks.memory_gcs import LAT0_E7, NAN, acks, download, item, upload, waypoints


def make(flavour: str, system_id: int = 1, **kw: Any) -> MockVehicle:
    return MockVehicle(VehicleSpec(system_id, flavour, **kw))


def command(link: MemoryLink, cmd: int, *params: float, target: int = 1) -> list[int]:
    start = len(link.received)
    p = [*params, *([0.0] * (7 - len(params)))]
    link.send(m.MAVLink_command_long_message(target, 1, cmd, 0, *p))
    link.run(0.05)
    return [a.result for a in link.of_type("COMMAND_ACK", start) if a.command == cmd]


def test_px4_download_ends_on_the_gcs_final_ack() -> None:
    vehicle = make("px4")
    link = MemoryLink(vehicle)
    assert upload(link, waypoints(3)) == m.MAV_MISSION_ACCEPTED
    assert len(download(link)) == 3
    link.run(0.05)
    assert not vehicle.sender.busy


def test_px4_download_serves_a_repeat_of_the_previous_item_but_ends_on_a_skipped_seq() -> None:
    vehicle = make("px4")
    link = MemoryLink(vehicle)
    assert upload(link, waypoints(4)) == m.MAV_MISSION_ACCEPTED
    link.send(m.MAVLink_mission_request_list_message(1, 1, 0))
    for seq in (0, 1, 1):  # the second request for 1 is a re-request: served again
        link.send(m.MAVLink_mission_request_int_message(1, 1, seq, 0))
    link.run(0.05)
    assert [i.seq for i in link.of_type("MISSION_ITEM_INT")] == [0, 1, 1]
    start = len(link.received)
    link.send(m.MAVLink_mission_request_int_message(1, 1, 3, 0))  # skips 2
    link.run(0.05)
    assert acks(link, start) == [m.MAV_MISSION_ERROR]
    assert not vehicle.sender.busy


def test_ardupilot_refuses_a_download_while_receiving() -> None:
    link = MemoryLink(make("ardupilot"))
    link.send(m.MAVLink_mission_count_message(1, 1, 3, 0))
    link.run(0.02)
    link.send(m.MAVLink_mission_request_list_message(1, 1, 0))
    link.run(0.02)
    assert acks(link) == [m.MAV_MISSION_DENIED]


def test_px4_refuses_an_upload_while_a_download_is_open() -> None:
    """A download whose final ACK was lost keeps PX4 busy until its 5 s timeout."""
    link = MemoryLink(make("px4"))
    assert upload(link, waypoints(2)) == m.MAV_MISSION_ACCEPTED
    link.send(m.MAVLink_mission_request_list_message(1, 1, 0))
    link.send(m.MAVLink_mission_request_int_message(1, 1, 0, 0))
    link.run(0.05)
    assert upload(link, waypoints(2), timeout_s=0.5) == m.MAV_MISSION_ERROR
    link.run(5.5)
    assert upload(link, waypoints(2)) == m.MAV_MISSION_ACCEPTED


def test_vehicles_on_one_link_ignore_messages_for_other_system_ids() -> None:
    one, two = make("px4", 1), make("ardupilot", 2)
    link = MemoryLink(one, two)  # every GCS message reaches both, as with MAVSDK
    assert upload(link, waypoints(3, target=2), target=2) == m.MAV_MISSION_ACCEPTED
    assert one.store.count(0) == 0 and two.store.count(0) == 3 + 0  # ArduPilot: item 0 is the home slot
    assert one.ignored_for_others >= 4 and "MISSION_COUNT" not in one.received
    assert {msg.get_srcSystem() for msg in link.of_type("MISSION_REQUEST")} == {2}


def test_autopilot_version_answers_request_message_with_mission_int_and_mavlink2() -> None:
    link = MemoryLink(make("px4"))
    assert command(link, m.MAV_CMD_REQUEST_MESSAGE, m.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == [m.MAV_RESULT_ACCEPTED]
    (version,) = link.of_type("AUTOPILOT_VERSION")
    assert version.capabilities & m.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    assert version.capabilities & m.MAV_PROTOCOL_CAPABILITY_MAVLINK2


def test_fault_can_hide_the_mission_int_capability() -> None:
    link = MemoryLink(make("px4", faults=FaultSpec(mission_int_capability=False)))
    command(link, m.MAV_CMD_REQUEST_MESSAGE, m.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    (version,) = link.of_type("AUTOPILOT_VERSION")
    assert not version.capabilities & m.MAV_PROTOCOL_CAPABILITY_MISSION_INT


def test_unknown_commands_are_unsupported() -> None:
    assert command(MemoryLink(make("ardupilot")), m.MAV_CMD_DO_FLIGHTTERMINATION, 1) == [m.MAV_RESULT_UNSUPPORTED]


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
def test_heartbeat_names_the_autopilot(flavour: str) -> None:
    link = MemoryLink(make(flavour))
    link.run(0.1)
    beat = link.of_type("HEARTBEAT")[0]
    assert beat.autopilot == (m.MAV_AUTOPILOT_PX4 if flavour == "px4" else m.MAV_AUTOPILOT_ARDUPILOTMEGA)
    assert beat.type == m.MAV_TYPE_QUADROTOR


def test_set_mission_current_is_confirmed_by_mission_current() -> None:
    link = MemoryLink(make("px4"))
    assert upload(link, waypoints(4)) == m.MAV_MISSION_ACCEPTED
    start = len(link.received)
    assert command(link, m.MAV_CMD_DO_SET_MISSION_CURRENT, 2) == [m.MAV_RESULT_ACCEPTED]
    assert [c.seq for c in link.of_type("MISSION_CURRENT", start)][-1] == 2
    assert command(link, m.MAV_CMD_DO_SET_MISSION_CURRENT, 9) == [m.MAV_RESULT_DENIED]


@pytest.mark.parametrize(("flavour", "first"), [("px4", 0), ("ardupilot", 1)])
def test_started_mission_reaches_every_item_in_order_at_the_mission_speed(flavour: str, first: int) -> None:
    vehicle = make(flavour, time_scale=10.0, default_speed_m_s=5.0, home_lat_deg=47.3977419, home_lon_deg=8.5455938)
    link = MemoryLink(vehicle)
    takeoff = item(1, command=m.MAV_CMD_NAV_TAKEOFF, params=(0.0, 0.0, 0.0, NAN), x=LAT0_E7)
    speed = item(2, command=m.MAV_CMD_DO_CHANGE_SPEED, frame=m.MAV_FRAME_MISSION, params=(1.0, 10.0, -1.0, 0.0))
    # item 0 is over home (ArduPilot: home itself), the waypoints 3..6 are 10 m apart northwards (900 degE7)
    plan = [item(0), takeoff, speed, *[item(i) for i in range(3, 7)]]
    assert upload(link, plan) == m.MAV_MISSION_ACCEPTED
    assert command(link, m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == [m.MAV_RESULT_ACCEPTED]
    assert command(link, m.MAV_CMD_MISSION_START) == [m.MAV_RESULT_ACCEPTED]
    started_s = link.now_s
    while not vehicle.flight.finished and link.now_s < started_s + 5.0:
        link.run(0.01)
    # the climb to 30 m at 3 m/s (10 s), then 60 m less the 2 m acceptance radius of each of the 4 legs = 52 m at
    # 10 m/s (not the default 5): 15.2 s at 10 simulated seconds per wall second, 0.05 s of it flown while
    # the command was being acknowledged
    assert link.now_s - started_s == pytest.approx(1.47, abs=0.03)
    reached = [r.seq for r in link.of_type("MISSION_ITEM_REACHED")]
    assert sorted(set(reached)) == list(range(first, 7)) and reached[: 7 - first] == list(range(first, 7))
    states = [c.mission_state for c in link.of_type("MISSION_CURRENT")]
    assert states[-1] == m.MISSION_STATE_COMPLETE and m.MISSION_STATE_ACTIVE in states


@pytest.mark.parametrize(("flavour", "first"), [("px4", 0), ("ardupilot", 1)])
def test_a_finished_mission_starts_again_from_its_first_item_after_a_shorter_one_is_uploaded(
    flavour: str, first: int
) -> None:
    # the next sortie: a new, shorter mission after one flown to its end (ArduPilot's AP_Mission::resume starts
    # a completed mission from its first command; PX4 starts a new mission from item 0)
    vehicle = make(flavour, time_scale=50.0, home_lat_deg=47.3977419, home_lon_deg=8.5455938)
    link = MemoryLink(vehicle)
    takeoff = item(1, command=m.MAV_CMD_NAV_TAKEOFF, params=(0.0, 0.0, 0.0, NAN), x=LAT0_E7)
    assert upload(link, [item(0), takeoff, *[item(i) for i in range(2, 6)]]) == m.MAV_MISSION_ACCEPTED
    assert command(link, m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == [m.MAV_RESULT_ACCEPTED]
    assert command(link, m.MAV_CMD_MISSION_START) == [m.MAV_RESULT_ACCEPTED]
    started_s = link.now_s
    while not vehicle.flight.finished and link.now_s < started_s + 10.0:
        link.run(0.01)
    assert vehicle.flight.finished and vehicle.store.current_seq >= 3
    assert upload(link, [item(0), takeoff, item(2)]) == m.MAV_MISSION_ACCEPTED
    mark = len(link.of_type("MISSION_ITEM_REACHED"))
    assert command(link, m.MAV_CMD_MISSION_START) == [m.MAV_RESULT_ACCEPTED]
    again_s = link.now_s
    while not vehicle.flight.finished and link.now_s < again_s + 10.0:
        link.run(0.01)
    reached = [r.seq for r in link.of_type("MISSION_ITEM_REACHED")[mark:]]
    assert vehicle.flight.finished and reached[0] == first and sorted(set(reached)) == list(range(first, 3))


def test_ardupilot_next_sortie_started_by_mode_and_mission_start_at_once_flies_from_its_first_item() -> None:
    # MAVSDK starts an ArduPilot mission with DO_SET_MODE(AUTO) and MISSION_START back to back. After a sortie
    # flown to its final LAND, the next sortie's mission is written in place (ArduPilot keeps its current item):
    # the second command must resume where the first one started (the first item), not at the old sortie's
    # current item, which is the new mission's LAND too (that once sent a vehicle straight down, disarmed
    # before a heartbeat said it was armed)
    vehicle = make("ardupilot", time_scale=50.0, home_lat_deg=47.3977419, home_lon_deg=8.5455938)
    link = MemoryLink(vehicle)
    takeoff = item(1, command=m.MAV_CMD_NAV_TAKEOFF, params=(0.0, 0.0, 0.0, NAN), x=LAT0_E7)
    land = item(6, command=m.MAV_CMD_NAV_LAND, x=LAT0_E7)
    for sortie in (1, 2):
        assert upload(link, [item(0), takeoff, *[item(i) for i in range(2, 6)], land]) == m.MAV_MISSION_ACCEPTED
        assert command(link, m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == [m.MAV_RESULT_ACCEPTED]
        mark = len(link.received)
        for cmd, params in ((m.MAV_CMD_DO_SET_MODE, (1.0, 3.0)), (m.MAV_CMD_MISSION_START, ())):
            link.send(m.MAVLink_command_long_message(1, 1, cmd, 0, *params, *([0.0] * (7 - len(params)))))
        started_s = link.now_s
        while vehicle.armed and link.now_s < started_s + 10.0:
            link.run(0.01)
        assert [a.result for a in link.of_type("COMMAND_ACK", mark)] == [m.MAV_RESULT_ACCEPTED] * 2
        reached = [r.seq for r in link.of_type("MISSION_ITEM_REACHED", mark)]
        assert reached[0] == 1 and sorted(set(reached)) == list(range(1, 7)), f"sortie {sortie}"
        assert vehicle.flight.finished and not vehicle.armed and vehicle.store.current_seq == 6
        assert link.now_s - started_s > 0.5  # the whole mission flown (~35 simulated s), not just the landing


def test_px4_mission_mode_command_starts_the_mission() -> None:
    vehicle = make("px4", time_scale=100.0)
    link = MemoryLink(vehicle)
    assert upload(link, waypoints(2)) == m.MAV_MISSION_ACCEPTED
    assert command(link, m.MAV_CMD_DO_SET_MODE, 1, 4, 4) == [m.MAV_RESULT_ACCEPTED]  # AUTO / MISSION
    assert vehicle.flight.flying
    assert command(link, m.MAV_CMD_DO_SET_MODE, 1, 4, 3) == [m.MAV_RESULT_ACCEPTED]  # AUTO / LOITER
    assert not vehicle.flight.flying


def test_start_without_a_mission_is_denied() -> None:
    assert command(MemoryLink(make("ardupilot")), m.MAV_CMD_MISSION_START) == [m.MAV_RESULT_DENIED]


def test_ardupilot_refuses_to_clear_the_mission_it_is_flying() -> None:
    link = MemoryLink(make("ardupilot", time_scale=0.001))
    assert upload(link, waypoints(3)) == m.MAV_MISSION_ACCEPTED
    command(link, m.MAV_CMD_MISSION_START)
    start = len(link.received)
    link.send(m.MAVLink_mission_clear_all_message(1, 1, 0))
    link.run(0.05)
    assert acks(link, start) == [m.MAV_MISSION_ERROR]


@pytest.mark.parametrize(("fault", "expected"), [(m.MAV_MISSION_NO_SPACE, 4), (m.MAV_MISSION_DENIED, 14)])
def test_nack_fault_on_count(fault: int, expected: int) -> None:
    link = MemoryLink(make("px4", faults=FaultSpec(nack_count_result=fault)))
    assert upload(link, waypoints(2)) == expected


def test_nack_fault_on_item_k_rejects_exactly_that_item() -> None:
    vehicle = make("px4", faults=FaultSpec(nack_item_seq=2, nack_item_result=m.MAV_MISSION_INVALID_PARAM7))
    link = MemoryLink(vehicle)
    assert upload(link, waypoints(5)) == m.MAV_MISSION_INVALID_PARAM7
    assert [r.seq for r in link.of_type("MISSION_REQUEST_INT")] == [0, 1, 2]
    fence = [item(i, command=5001, params=(3.0, 0, 0, 0), mission_type=1) for i in range(3)]
    assert upload(link, fence, mission_type=1) == m.MAV_MISSION_ACCEPTED  # the fault targets missions


def test_silent_fault_stops_all_transmission_after_k_items() -> None:
    vehicle = make("ardupilot", faults=FaultSpec(silent_after_items=2))
    link = MemoryLink(vehicle)
    assert upload(link, waypoints(5), timeout_s=3.0) is None
    start = len(link.received)
    link.run(3.0)
    assert link.received[start:] == []  # no heartbeat either
    assert vehicle.receiver.items_received == 2


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
def test_land_mode_lands_where_it_is_and_disarms_and_in_air_disarm_is_refused(flavour: str) -> None:
    vehicle = make(flavour, time_scale=10.0)
    link = MemoryLink(vehicle)
    takeoff = item(1, command=m.MAV_CMD_NAV_TAKEOFF, params=(0.0, 0.0, 0.0, NAN), x=0)
    takeoff.y = 0
    assert upload(link, [item(0), takeoff, item(2)]) == m.MAV_MISSION_ACCEPTED
    assert command(link, m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == [m.MAV_RESULT_ACCEPTED]
    assert command(link, m.MAV_CMD_MISSION_START) == [m.MAV_RESULT_ACCEPTED]
    link.run(0.3)  # 3.5 s with the 0.05 s of the command: climbing through 10.5 m
    assert vehicle.flight.in_air and vehicle.flight.alt_m == pytest.approx(10.5, abs=0.7)
    refused = m.MAV_RESULT_TEMPORARILY_REJECTED if flavour == "px4" else m.MAV_RESULT_FAILED
    assert command(link, m.MAV_CMD_COMPONENT_ARM_DISARM, 0) == [refused]
    assert command(link, m.MAV_CMD_NAV_LAND) == [m.MAV_RESULT_ACCEPTED]
    link.run(1.0)  # 10 s: down at 1.5 m/s, then disarmed 1-2 s after touchdown
    assert not vehicle.flight.in_air and not vehicle.armed
    states = [s.landed_state for s in link.of_type("EXTENDED_SYS_STATE")]
    assert m.MAV_LANDED_STATE_LANDING in states and states[-1] == m.MAV_LANDED_STATE_ON_GROUND
    assert link.of_type("HEARTBEAT")[-1].custom_mode == vehicle.flavour.land_mode()


def test_arm_without_a_mission_is_refused_as_each_autopilot_does() -> None:
    assert command(MemoryLink(make("px4")), m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == [m.MAV_RESULT_TEMPORARILY_REJECTED]
    assert command(MemoryLink(make("ardupilot")), m.MAV_CMD_COMPONENT_ARM_DISARM, 1) == [m.MAV_RESULT_FAILED]


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
def test_set_message_interval_sets_the_position_rate_and_minus_one_stops_it(flavour: str) -> None:
    link = MemoryLink(make(flavour))
    link.run(2.0)
    assert 9 <= len(link.of_type("GLOBAL_POSITION_INT")) <= 11  # 5 Hz by default
    position = m.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
    assert command(link, m.MAV_CMD_SET_MESSAGE_INTERVAL, position, 500_000) == [m.MAV_RESULT_ACCEPTED]
    start = len(link.received)
    link.run(4.0)
    assert 7 <= len(link.of_type("GLOBAL_POSITION_INT", start)) <= 9  # 2 Hz as asked
    assert command(link, m.MAV_CMD_SET_MESSAGE_INTERVAL, position, -1) == [m.MAV_RESULT_ACCEPTED]
    start = len(link.received)
    link.run(1.0)
    assert link.of_type("GLOBAL_POSITION_INT", start) == [] and link.of_type("SYS_STATUS", start)  # the rest go on
    assert command(link, m.MAV_CMD_SET_MESSAGE_INTERVAL, position, 0) == [m.MAV_RESULT_ACCEPTED]
    start = len(link.received)
    link.run(2.0)
    assert 9 <= len(link.of_type("GLOBAL_POSITION_INT", start)) <= 11  # 0: back to the default
