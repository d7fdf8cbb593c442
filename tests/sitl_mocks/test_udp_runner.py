"""Mock vehicles over real UDP loopback, driven by a plain pymavlink GCS socket."""

from __future__ import annotations

import socket
import time

from sitl_mocks.dialect import MAVLink, MAVLinkMessage
from sitl_mocks.dialect import mavlink as m
from sitl_mocks.runner import MockRunner
from sitl_mocks.spec import UdpLinkSpec, VehicleSpec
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
