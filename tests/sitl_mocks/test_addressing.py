"""Reading target_system from raw datagrams (so that many mocks on one port skip others' traffic)."""

from __future__ import annotations

from typing import Any

import pytest

from sitl_mocks.addressing import peek_target_system
from sitl_mocks.dialect import MAVLink
from sitl_mocks.dialect import mavlink as m
from sitl_mocks.memory import MemoryLink
from sitl_mocks.spec import VehicleSpec
from sitl_mocks.vehicle import MockVehicle
from tests.sitl_mocks.memory_gcs import upload, waypoints


def _dummy_args(cls: Any, target: int) -> list[Any]:
    args: list[Any] = []
    for name, kind in zip(cls.fieldnames, cls.fieldtypes, strict=True):
        length = cls.array_lengths[cls.ordered_fieldnames.index(name)]
        if name == "target_system":
            args.append(target)
        elif kind == "char":
            args.append(b"ab")
        elif length:
            args.append([1] * length)
        else:
            args.append(1.5 if kind in ("float", "double") else 3)
    return args


@pytest.mark.parametrize("target", [0, 1, 7, 200])
def test_every_message_with_a_target_system_is_read_right_from_its_bytes(target: int) -> None:
    mav = MAVLink(None, 245, 190)
    checked = 0
    for cls in m.mavlink_map.values():
        if "target_system" not in cls.fieldnames:
            continue
        try:
            data = cls(*_dummy_args(cls, target)).pack(mav)
        except Exception:  # a message whose dummy values do not pack (enum range etc.): not this test's point
            continue
        assert peek_target_system(data) == target, cls.msgname
        checked += 1
    assert checked > 50


def test_what_cannot_be_read_safely_is_left_to_the_decoder() -> None:
    mav = MAVLink(None, 245, 190)
    heartbeat = m.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(mav)
    count = m.MAVLink_mission_count_message(3, 1, 5, 0).pack(mav)
    assert peek_target_system(heartbeat) is None  # no target field: for everyone
    assert peek_target_system(count + count) is None  # two frames in one datagram
    assert peek_target_system(count[:-1]) is None and peek_target_system(bytes(12)) is None


def test_a_vehicle_skips_other_systems_traffic_and_still_serves_its_own() -> None:
    one, two = MockVehicle(VehicleSpec(1, "px4")), MockVehicle(VehicleSpec(2, "ardupilot"))
    link = MemoryLink(one, two)  # every GCS message reaches both, as MAVSDK sends it
    assert upload(link, waypoints(4, target=2), target=2) == m.MAV_MISSION_ACCEPTED
    assert two.store.count(0) == 4 and one.store.count(0) == 0
    assert one.ignored_for_others >= 5 and one.received["MISSION_ITEM_INT"] == 0
