"""``sar-gcs demo``: daemon, mock fleet and client on loopback; plan, upload, verify, outputs."""

from __future__ import annotations

import json
from pathlib import Path

from gcs.commands.demo import demo_table
from gcs.config.load import DEFAULT_SCENARIO
from gcs.demo import run_demo
from gcs.outputs.plan_geojson import read_plan
from gcs.web.browser import browser_missing
from tests.integration.conftest import needs_planner


@needs_planner
def test_the_demo_plans_uploads_and_writes_its_outputs(tmp_path: Path) -> None:
    fast = tmp_path / "fast.toml"
    fast.write_text("[lost_person]\nwalkers = 400\n[evaluation]\npeople = 300\n[uplink]\ndiscovery_timeout_s = 5.0\n")
    out = tmp_path / "demo"
    said: list[str] = []
    result = run_demo((DEFAULT_SCENARIO, fast), out, 1.0, said.append)
    plan = read_plan(out / "plan.geojson")
    assert plan.properties["plan_id"] == result.document["properties"]["plan_id"]
    assert sorted(p.uav_id for p in plan.uav_paths) == ["uav1", "uav2", "uav3"]
    assert plan.properties["method"] == "pos"  # [planner] method: the demo plans with the default planner
    assert all(r["ok"] for r in result.upload["results"].values()) and set(result.held_items) == {
        "uav1",
        "uav2",
        "uav3",
    }
    for name in (
        "uav1.plan",
        "uav2.plan",
        "uav3.plan",
        "plan.kml",
        "mission_summary.json",
        "plan.png",
        "plan3d.png",
        "terrain.tif",
        "fleet.toml",
        "daemon/state.sqlite3",
    ):
        assert (out / name).is_file(), name
    qgc = json.loads((out / "uav2.plan").read_text())
    assert qgc["fileType"] == "Plan" and qgc["mission"]["firmwareType"] == 3  # ArduPilot
    assert 0.0 <= result.row["pos"] <= 1.0 and 0.0 < result.row["risk_pct_of_no_uav"] < 100.0
    assert result.row["flight_length_m"] > 1000.0
    assert any("the vehicles hold the plan" in line for line in said)
    missing = browser_missing()
    if missing is None:  # the live map's screenshot: a PNG of the whole page
        assert (out / "map.png").read_bytes().startswith(b"\x89PNG") and out / "map.png" in result.files
    else:
        assert any(line == f"map screenshot skipped: {missing}" for line in said)
    table = demo_table("paper", "weighted", "agent", result.row).splitlines()
    assert len(table) == 3 and "found %" in table[1]
    assert f"{result.row['found_pct']:.1f}" in table[2] and f"{result.row['flight_length_m']:.0f}" in table[2]
