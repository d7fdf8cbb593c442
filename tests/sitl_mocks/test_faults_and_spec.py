"""The faulty link (seeded loss, latency, duplication, reordering) and the spec validation."""

from __future__ import annotations

import random
from collections.abc import Callable
from typing import Any

import pytest

from sitl_mocks.dialect import mavlink as m
from sitl_mocks.faults import FaultyPipe
from sitl_mocks.memory import MemoryLink
from sitl_mocks.spec import FaultSpec, UdpLinkSpec, VehicleSpec
from sitl_mocks.vehicle import MockVehicle
from tests.sitl_mocks.memory_gcs import download, serve_requests, upload, waypoints


def pipe(seed: int = 1, loss: float = 0.0, **kw: Any) -> FaultyPipe:
    return FaultyPipe(loss, FaultSpec(seed=seed, **kw), random.Random(seed))


def test_loss_drops_about_the_configured_share_and_is_reproducible() -> None:
    runs = []
    for _ in range(2):
        p = pipe(seed=7, loss=0.3)
        for i in range(2000):
            p.push(bytes([i % 256]), 0.0)
        runs.append(p.pop_due(0.0))
    assert runs[0] == runs[1]
    assert 0.27 < 1 - len(runs[0]) / 2000 < 0.33


def test_latency_delays_delivery() -> None:
    p = pipe(latency_s=0.2)
    p.push(b"a", 1.0)
    assert p.pop_due(1.19) == [] and p.pop_due(1.2) == [b"a"]


def test_duplicates_arrive_twice_and_reordering_lets_later_datagrams_overtake() -> None:
    dup = pipe(duplicate_prob=1.0)
    dup.push(b"a", 0.0)
    assert dup.pop_due(0.0) == [b"a", b"a"]
    p = pipe(seed=3, reorder_prob=0.5, reorder_delay_s=0.05)
    for i in range(50):
        p.push(bytes([i]), i * 0.001)
    order = [d[0] for d in p.pop_due(1.0)]
    assert sorted(order) == list(range(50)) and order != list(range(50))


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
def test_duplicated_and_reordered_packets_pass_px4_but_trip_ardupilot(flavour: str) -> None:
    """PX4 ignores stray items; ArduPilot answers them INVALID_SEQUENCE (which a GCS takes as failure)."""
    faults = FaultSpec(seed=5, duplicate_prob=0.2, reorder_prob=0.2, reorder_delay_s=0.02)
    vehicle = MockVehicle(VehicleSpec(1, flavour, faults=faults))
    link = MemoryLink(vehicle)
    result = upload(link, waypoints(20))
    if flavour == "px4":
        assert result == m.MAV_MISSION_ACCEPTED
        assert [i.seq for i in download(link)] == list(range(20))
    else:
        assert m.MAV_MISSION_INVALID_SEQUENCE in [a.type for a in link.of_type("MISSION_ACK")]


def test_a_blackout_silences_both_ways_for_its_duration_then_the_link_recovers() -> None:
    vehicle = MockVehicle(VehicleSpec(1, "px4", faults=FaultSpec(blackout_after_items=2, blackout_s=2.0)))
    link = MemoryLink(vehicle)
    items = waypoints(5)
    link.send(m.MAVLink_mission_count_message(1, 1, 5, 0))
    link.run(0.02)
    for seq in (0, 1):
        link.send(items[seq])
        link.run(0.02)
    started = len(link.received)
    link.send(items[2])  # dropped: the link is dark
    link.run(1.9)
    assert link.received[started:] == [] and vehicle.receiver.active is not None
    assert vehicle.receiver.active.next_seq == 2  # it kept re-requesting into the dark
    link.run(0.4)
    assert [r.seq for r in link.of_type("MISSION_REQUEST_INT", started)][-1] == 2  # heard again
    assert serve_requests(link, items, 1, 0, 5.0) == m.MAV_MISSION_ACCEPTED


def test_lossy_link_still_delivers_a_plan_given_time() -> None:
    faults = FaultSpec(seed=11, loss_to_vehicle=0.1, loss_from_vehicle=0.1)
    vehicle = MockVehicle(VehicleSpec(1, "px4", faults=faults))
    link = MemoryLink(vehicle)
    result = None
    for _ in range(5):  # a simple GCS that never gives up on an item, but may lose the final ACK
        result = upload(link, waypoints(30), timeout_s=30.0)
        if result is not None:
            break
    assert vehicle.store.count(0) == 30


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: FaultSpec(loss_to_vehicle=1.5), "faults.loss_to_vehicle"),
        (lambda: FaultSpec(latency_s=-1.0), "faults.latency_s"),
        (lambda: FaultSpec(nack_item_result=99), "faults.nack_item_result"),
        (lambda: FaultSpec(blackout_s=-1.0), "faults.blackout_s"),
        (lambda: FaultSpec(blackout_after_items=-2), "faults.blackout_after_items"),
        (lambda: VehicleSpec(0, "px4"), "system_id"),
        (lambda: VehicleSpec(3, "inav"), "flavour"),
        (lambda: VehicleSpec(3, "px4", mission_capacity=-1), "mission_capacity"),
        (lambda: VehicleSpec(3, "px4", time_scale=0.0), "time_scale"),
        (lambda: UdpLinkSpec(bind_port=70000), "link.bind_port"),
    ],
)
def test_spec_errors_name_the_field(make: Callable[[], object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        make()
