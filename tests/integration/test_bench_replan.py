"""``sar-gcs bench replan`` on the paper scenario: a real ``sar-gcs serve`` child replans on each clue."""

from __future__ import annotations

import json
import statistics
from pathlib import Path

from gcs.cli import main
from gcs.config.load import DEFAULT_SCENARIO
from tests.integration.conftest import needs_planner

FAST = """
[lost_person]
walkers = 400
[planner]
time_budget_s = 0.5
pos_particles = 500
pos_seed_time_budget_s = 1.0
"""


@needs_planner
def test_each_clue_gives_an_automatic_plan_and_the_figures_are_written(tmp_path: Path) -> None:
    fast = tmp_path / "fast.toml"
    fast.write_text(FAST)
    out = tmp_path / "replan.json"
    args = ["bench", "replan", "--scenario", str(DEFAULT_SCENARIO), "--config", str(fast), "--clues", "2"]
    assert main([*args, "--json", str(out)]) == 0
    r = json.loads(out.read_text())
    assert (r["scenario"], r["clues"], len(r["replan_latencies_s"])) == ("paper", 2, 2)
    assert r["replan_latency_s_median"] == statistics.median(r["replan_latencies_s"])
    # each latency holds its plan's planner time (the replan was the daemon's, after the clue was put)
    assert all(0.0 < p < t for p, t in zip(r["replan_planner_s"], r["replan_latencies_s"], strict=True))
    assert r["status_samples"] > 10 and 0.0 < r["status_median_ms"] <= r["status_p95_ms"]
    assert r["first_plan_s"] > 0.0
