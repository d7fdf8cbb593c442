"""``sar-gcs mock-fleet``: the vehicles of a config come up, take an upload and say what they received."""

from __future__ import annotations

import argparse
import threading
import time
from pathlib import Path

import pytest

from gcs.cli import main
from gcs.commands import mock_fleet
from gcs.commands.upload import fleet_uploader
from gcs.config.load import load_config
from tests.gcs.uplink_support import FAST, free_udp_port, plan


def test_mock_fleet_serves_the_configured_vehicles_until_its_time_is_up(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    port = free_udp_port()
    config = tmp_path / "fleet.toml"
    config.write_text(f"""
[[fleet]]
uav_id = "alpha"
connection_url = "udpin://127.0.0.1:{port}"
system_id = 3
autopilot = "px4"

[[fleet]]
uav_id = "bravo"
connection_url = "udpin://127.0.0.1:{port}"
system_id = 4
autopilot = "ardupilot"

[[mock_fleet.vehicles]]
uav_id = "bravo"
mission_capacity = 5
""")
    args = argparse.Namespace(config=[config], duration_s=3.0)
    server = threading.Thread(target=mock_fleet.run, args=(args,))
    started = time.monotonic()
    server.start()
    try:
        vehicles = load_config(config).fleet
        missions = {"alpha": plan("alpha", "px4", fence=0, rally=0), "bravo": plan("bravo", "ardupilot", rally=0)}
        results = fleet_uploader(FAST)(vehicles, missions)
    finally:
        server.join(10.0)
    assert not server.is_alive() and time.monotonic() - started < 7.0
    assert results["alpha"].ok
    assert results["bravo"].reason == "TOO_MANY_MISSION_ITEMS"
    out = capsys.readouterr().out
    assert "alpha: px4 system id 3" in out and "bravo: ardupilot system id 4" in out
    assert "alpha: received MISSION_COUNT 9 (type 0)" in out
    assert "alpha: upload complete: 9 items (type 0)" in out
    assert "bravo: STATUSTEXT 'Only 5 items are supported'" in out
    assert f"alpha: holds mission {len(missions['alpha'].mission)}, fence 0, rally 0 items" in out


def test_a_bad_mock_fleet_value_exits_2_naming_key_value_and_unit(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    config = tmp_path / "fleet.toml"
    config.write_text("""
[[fleet]]
uav_id = "alpha"
connection_url = "udpin://127.0.0.1:14550"
system_id = 3
autopilot = "px4"

[[mock_fleet.vehicles]]
uav_id = "alpha"
latency_s = -0.5
""")
    assert main(["mock-fleet", "--config", str(config), "--duration-s", "0.1"]) == 2
    captured = capsys.readouterr()
    assert captured.err.strip() == (
        "sar-gcs mock-fleet: error: mock_fleet.vehicles[0].latency_s: must be >= 0 s, got -0.5 s"
    )
    assert captured.out == ""
