"""``sar-gcs exercise``: a simulated incident through the real daemon and mocks that fly, sortie after sortie."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gcs.config.load import DEFAULT_SCENARIO
from gcs.exercise.run import run_exercise
from gcs.service.times import parse_time
from tests.integration.conftest import needs_planner

FAST = """
[exercise]
max_sorties = 2
turnaround_s = 120.0
planner_time_budget_s = 0.5
planner_seed_time_budget_s = 0.5
searchers = ["anticipated"]

[lost_person]
walkers = 3000
"""


@needs_planner
def test_an_exercise_flies_sorties_one_after_another_and_the_daemon_learns_from_them(tmp_path: Path) -> None:
    extra = tmp_path / "fast.toml"
    extra.write_text(FAST)
    out = tmp_path / "out"
    result = run_exercise((DEFAULT_SCENARIO, extra), 0, out, 60.0, lambda _line: None)
    kinds = [e["kind"] for e in result.timeline]
    assert kinds[0] == "inputs" and kinds[-1] in ("found", "not found")
    sorties = [e for e in result.timeline if e["kind"] == "planned"]
    launched = [e for e in result.timeline if e["kind"] == "launched"]
    landed = [e for e in result.timeline if e["kind"] == "landed"]
    if result.found is None or result.found.time_s > launched[-1]["t_s"]:
        assert len(sorties) == len(launched) == len(landed) == 2
    # each sortie is planned for its own time, and launches only after the last one landed and was turned around
    for before, after in zip(landed, launched[1:], strict=False):
        assert after["t_s"] >= before["t_s"] + 120.0 - 1.0
    assert all(parse_time(a["at_utc"], "at_utc") < parse_time(b["at_utc"], "at_utc")
               for a, b in zip(sorties, sorties[1:], strict=False))  # fmt: skip
    # the pictures of the belief before each sortie, and the tracks the daemon recorded of every vehicle
    assert sorted(p.name for p in out.glob("belief_*.png")) == [f"belief_{k + 1}.png" for k in range(len(sorties))]
    tracks = json.loads((out / "tracks.geojson").read_text())["features"]
    flown = [f for f in tracks if f["properties"]["kind"] == "uav"]
    assert len(flown) == 3 * len(launched)  # one flown track per vehicle and sortie
    for f in flown:
        times = [parse_time(t, "t") for t in f["properties"]["times_utc"]]
        # positions come at most at 2 Hz, fewer on a loaded machine (a fresh-clone CI run recorded 9 in one sortie)
        assert len(times) >= 5 and times == sorted(times)
    summary = json.loads((out / "timeline.json").read_text())
    assert summary["time_scale"] == 60.0 and summary["timeline"] == result.timeline
    # the second plan was made on a belief that knew the first sortie: the probability that the search should
    # already have found the person (the belief's pos_so_far) was 0 before it and has grown by the second
    beliefs = [e for e in result.timeline if e["kind"] == "belief"]
    assert beliefs[0]["pos_so_far"] == pytest.approx(0.0, abs=1e-9)
    if len(beliefs) > 1:
        assert beliefs[1]["pos_so_far"] > 0.05


def test_an_exercise_refuses_a_bad_time_scale() -> None:
    from gcs.commands.exercise import run

    class Args:
        scenario, config, seed, out, time_scale = DEFAULT_SCENARIO, [], 0, Path("unused"), 0.0

    with pytest.raises(SystemExit, match="time-scale"):
        run(Args())  # type: ignore[arg-type]
