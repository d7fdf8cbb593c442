"""``sar-gcs bench upload``: the synthetic surveys are valid plans of the stated size, and the JSON holds
the contract keys with figures that match the printed table."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gcs.bench.upload import survey
from gcs.cli import build_parser
from gcs.mission.items import MavCmd
from gcs.uplink.validate import plan_problem


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_survey_has_exactly_the_items_asked_for_and_is_a_valid_plan(autopilot: str) -> None:
    mission = survey("uav1", autopilot, 500, 0.0)
    assert len(mission.mission) == 500
    assert plan_problem(0, mission.mission) is None and plan_problem(1, mission.fence) is None
    commands = [item.command for item in mission.mission]
    assert commands[-1] == MavCmd.NAV_RETURN_TO_LAUNCH
    assert commands[0] == (MavCmd.NAV_WAYPOINT if autopilot == "ardupilot" else MavCmd.NAV_TAKEOFF)  # home first
    assert commands.count(MavCmd.NAV_WAYPOINT) >= 490


def test_small_benchmark_writes_the_contract_keys(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "bench.json"
    # loss behaviour is covered by the fleet tests; here the "lossy" run is clean so that it is quick
    argv = ["bench", "upload", "--vehicles", "2", "--items", "12", "--loss", "0.0", "--json", str(out)]
    args = build_parser().parse_args(argv)  # not main(): that would reconfigure logging for the test run
    assert args.run(args) == 0
    result = json.loads(out.read_text())
    assert {"vehicles", "items_per_vehicle", "time_s", "time_s_loss10", "completed_loss10"} <= result.keys()
    assert (result["vehicles"], result["items_per_vehicle"], result["completed"]) == (2, 12, 2)
    assert 0 < result["time_s"] < 5.0 and 0 < result["time_s_loss10"] < 5.0
    assert result["completed_loss10"] == sum(v["loss10"]["ok"] for v in result["per_vehicle"].values()) == 2
    table = capsys.readouterr().out
    assert f"clean: 2/2 ok in {result['time_s']:.2f} s" in table
    assert {v["autopilot"] for v in result["per_vehicle"].values()} == {"px4", "ardupilot"}


def test_the_benchmark_can_follow_telemetry_while_it_transfers(tmp_path: Path) -> None:
    out = tmp_path / "bench.json"
    argv = ["bench", "upload", "--vehicles", "2", "--items", "12", "--skip-loss", "--telemetry", "--json", str(out)]
    args = build_parser().parse_args(argv)
    assert args.run(args) == 0
    result = json.loads(out.read_text())
    assert result["telemetry"] is True and result["completed"] == 2 and 0 < result["time_s"] < 5.0


def test_an_added_link_delay_is_paid_on_every_round_trip(tmp_path: Path) -> None:
    """PX4 serves one item per round trip both ways: 12 items up and 12 down at 2 x 10 ms each take at
    least 0.48 s; on loopback the same run takes a fraction of that (checked in the same test)."""
    times = {}
    for latency_ms in (0.0, 10.0):
        out = tmp_path / f"bench_{latency_ms:g}.json"
        argv = ["bench", "upload", "--vehicles", "1", "--items", "12", "--skip-loss", "--json", str(out)]
        args = build_parser().parse_args([*argv, "--latency-ms", str(latency_ms)])
        assert args.run(args) == 0
        result = json.loads(out.read_text())
        assert result["latency_ms"] == latency_ms and result["completed"] == 1
        times[latency_ms] = result["time_s"]
    assert times[10.0] >= 24 * 0.020
    assert times[0.0] < times[10.0] / 2


def test_a_negative_link_delay_is_refused_by_name(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        build_parser().parse_args(["bench", "upload", "--latency-ms", "-5"])
    assert "--latency-ms" in capsys.readouterr().err
