"""The daemon's long-lived fleet: opened at startup, links followed by heartbeat, closed at shutdown (real UDP)."""

from __future__ import annotations

import socket
from collections.abc import Callable
from pathlib import Path
from typing import Any

from gcs.service.client import Client
from gcs.service.daemon import Daemon
from gcs.service.embedded import RunningDaemon
from sitl_mocks.runner import MockRunner
from sitl_mocks.spec import UdpLinkSpec, VehicleSpec
from tests.gcs.uplink_support import free_udp_port
from tests.integration.conftest import FAST_UPLINK, daemon_app, endpoint, wait_until

HEARTBEAT_TIMEOUT_S = 1.0


def _mock(port: int) -> MockRunner:
    return MockRunner([(VehicleSpec(9, "px4", name="uav9", heartbeat_interval_s=0.2), UdpLinkSpec(gcs_port=port))])


def _bindable(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
        return True


def test_a_configured_vehicles_link_goes_lost_when_it_stops_and_up_when_it_returns(
    tmp_path: Path, open_client: Callable[..., Client]
) -> None:
    port = free_udp_port()
    fleet = [{"uav_id": "uav9", "connection_url": f"udpin://127.0.0.1:{port}", "system_id": 9, "autopilot": "px4"}]
    uplink = {**FAST_UPLINK, "heartbeat_timeout_s": HEARTBEAT_TIMEOUT_S}
    app = daemon_app(tmp_path, ("alpha",), listen=endpoint(), more={"fleet": fleet, "uplink": uplink})
    mock = _mock(port).start()
    try:
        with RunningDaemon(Daemon(app)):
            assert not _bindable(port)  # the daemon opened the vehicle's connection at startup
            c = open_client(app, "alpha")

            def link(heartbeat: str) -> dict[str, Any] | None:
                (vehicle,) = c.status()["fleet"]
                got = vehicle["link"]
                return got if got["heartbeat"] == heartbeat else None

            up = wait_until(lambda: link("connected"))
            assert (up["state"], up["source"]) == ("up", "heartbeat") and up["heartbeat_age_s"] < HEARTBEAT_TIMEOUT_S
            mock.stop()
            lost = wait_until(lambda: link("lost"), timeout_s=5.0)
            assert lost["state"] == "down" and lost["heartbeat_age_s"] > HEARTBEAT_TIMEOUT_S
            mock = _mock(port).start()  # the same system id comes back (a reboot)
            back = wait_until(lambda: link("connected"), timeout_s=5.0)
            assert back["state"] == "up" and back["heartbeat_age_s"] < HEARTBEAT_TIMEOUT_S
        assert _bindable(port)  # the shutdown closed the fleet (and MAVSDK's socket)
    finally:
        mock.stop()
