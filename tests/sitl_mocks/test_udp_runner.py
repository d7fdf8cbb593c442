"""Mock vehicles over real UDP loopback, driven by a plain pymavlink GCS socket."""

from __future__ import annotations

import socket
import time

import pytest

from sitl_mocks.dialect import MAVLink, MAVLinkMessage
from sitl_mocks.dialect import mavlink as m
from sitl_mocks.faults import FaultyLink
from sitl_mocks.runner import TICK_S, MockRunner, next_wait_s
from sitl_mocks.spec import FaultSpec, UdpLinkSpec, VehicleSpec
from sitl_mocks.vehicle import MockVehicle
from tests.sitl_mocks.memory_gcs import waypoints


class UdpGcs:
    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.port = self.sock.getsockname()[1]
        self.mav = MAVLink(None, 245, 190)
        self.peers: dict[int, tuple[str, int]] = {}

    def receive(self, duration_s: float) -> list[MAVLinkMessage]:
        got: list[MAVLinkMessage] = []
        end = time.monotonic() + duration_s
        while time.monotonic() < end:
            try:
                data, peer = self.sock.recvfrom(65535)
            except TimeoutError:
                continue
            for msg in self.mav.parse_buffer(data) or ():
                self.peers[msg.get_srcSystem()] = peer
                got.append(msg)
        return got

    def send(self, msg: MAVLinkMessage) -> None:
        data = msg.pack(self.mav)
        for peer in self.peers.values():  # like MAVSDK: to every remote
            self.sock.sendto(data, peer)


def test_vehicles_sharing_one_gcs_port_answer_only_for_themselves() -> None:
    gcs = UdpGcs()
    specs = [
        (VehicleSpec(i, flavour, heartbeat_interval_s=0.1), UdpLinkSpec(gcs_port=gcs.port))
        for i, flavour in ((1, "px4"), (2, "ardupilot"))
    ]
    try:
        with MockRunner(specs) as runner:
            beats = [msg for msg in gcs.receive(0.3) if msg.get_type() == "HEARTBEAT"]
            assert {b.get_srcSystem() for b in beats} == {1, 2}
            gcs.send(m.MAVLink_mission_count_message(2, 1, 2, 0))
            replies = gcs.receive(0.3)
            requests = [msg for msg in replies if msg.get_type() in ("MISSION_REQUEST", "MISSION_REQUEST_INT")]
            assert requests and {r.get_srcSystem() for r in requests} == {2}
            for item in waypoints(2, target=2):
                gcs.send(item)
                gcs.receive(0.05)
            assert runner.inspect(2, lambda v: v.store.count(0)) == 2
            assert runner.inspect(1, lambda v: (v.store.count(0), v.ignored_for_others > 0)) == (0, True)
            assert runner.port(1) != runner.port(2)
    finally:
        gcs.sock.close()


def test_the_runner_wakes_when_a_delayed_datagram_falls_due_not_at_its_next_tick() -> None:
    link = FaultyLink(MockVehicle(VehicleSpec(1, "px4", faults=FaultSpec(latency_s=0.002))))
    assert next_wait_s([link], 10.0) == TICK_S  # nothing queued: the tick
    link.to_vehicle.push(b"to the vehicle", 10.0)
    assert next_wait_s([link], 10.0) == pytest.approx(0.002)  # due before the tick: its own time
    assert next_wait_s([link], 10.0015) == pytest.approx(0.0005)
    assert next_wait_s([link], 10.01) == 0.0  # overdue: at once
    slow = FaultyLink(MockVehicle(VehicleSpec(2, "ardupilot", faults=FaultSpec(latency_s=0.5))))
    slow.from_vehicle.push(b"to the GCS", 10.0)
    assert next_wait_s([slow], 10.0) == TICK_S  # due after the tick: the tick comes first
    assert next_wait_s([slow, link], 10.0) == pytest.approx(0.002)
