"""``sar-gcs bench exercise`` on a toy incident: sorties follow one another, each policy learns what it should."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial import cKDTree

from gcs.bench.exercise import summarise, times_to_find
from gcs.bench.exercise_incident import Incident, PolicyRun
from gcs.bench.survival import half_found_s, median_cut
from gcs.config.load import DEFAULT_SCENARIO, load_config
from planner.context import make_context
from planner.searcher import tracks_from
from planner.sortie_world import world_at
from tests.gcs.test_bench_paper import TOY

EXERCISE = """
[exercise]
turnaround_s = 30.0
max_sorties = 2
searchers = ["late_slow"]
planner_time_budget_s = 0.2
planner_particles = 300
planner_seed_time_budget_s = 0.5
pattern_altitudes_m = [40.0]
pattern_aspects = [1.0]
"""


@pytest.fixture(scope="module")
def incident(tmp_path_factory: pytest.TempPathFactory) -> Incident:
    path = tmp_path_factory.mktemp("toy") / "toy.toml"
    toy = TOY.replace("search_duration_s = 400.0", "search_duration_s = 600.0").replace('"dynamic"', '"ring"')
    path.write_text(toy + EXERCISE)
    return Incident(load_config(DEFAULT_SCENARIO, path), 0)


@pytest.fixture(scope="module")
def runs(incident: Incident) -> dict[str, PolicyRun]:
    return {p: incident.run(p) for p in ("replan", "static", "patterns")}


def test_sorties_follow_one_another_after_landing_and_the_battery_swap(runs: dict[str, PolicyRun]) -> None:
    for run in runs.values():
        assert len(run.sorties) >= 2
        for before, after in zip(run.sorties, run.sorties[1:], strict=False):
            landed = max(float(t.times_s[-1]) for t in before.tracks)
            assert after.offset_s >= landed + 30.0 - 1e-6  # no sortie launches before the last one landed
        found = run.found_fraction
        assert np.all(np.diff(found) >= -1e-12) and 0.0 < found[-1] <= 1.0


def test_static_flies_its_first_plan_again_and_replan_does_not(runs: dict[str, PolicyRun]) -> None:
    static = runs["static"].sorties
    first, second = static[0].tracks[0], static[1].tracks[0]
    assert np.array_equal(first.positions_enu_m, second.positions_enu_m)
    assert second.times_s == pytest.approx(first.times_s + static[1].offset_s)
    replan = runs["replan"].sorties
    a, b = replan[0].tracks[0].positions_enu_m, replan[1].tracks[0].positions_enu_m
    assert a.shape != b.shape or not np.allclose(a, b)


def test_the_first_sortie_is_planned_once_for_every_policy(runs: dict[str, PolicyRun]) -> None:
    # nothing is searched before the first launch, so replan and static fly one plan, and patterns flies the
    # pattern that planning scored best (and seeded pos with)
    replan, static, patterns = (runs[p].sorties[0] for p in ("replan", "static", "patterns"))
    for a, b in zip(replan.tracks, static.tracks, strict=True):
        assert np.array_equal(a.positions_enu_m, b.positions_enu_m) and np.array_equal(a.times_s, b.times_s)
    assert replan.label == static.label == f"pos (its own seeds and {patterns.label})"
    assert patterns.planning_time_s < replan.planning_time_s


def test_the_daemons_planning_map_loses_mass_where_the_first_sortie_looked(
    incident: Incident, runs: dict[str, PolicyRun]
) -> None:
    flown = list(runs["replan"].sorties[0].tracks)
    until = runs["replan"].sorties[1].offset_s
    observed = make_context(replace(incident.world, observed=incident.observed(flown, until)), incident.params)
    prior = make_context(world_at(incident.world, until), incident.params)  # the same window, nothing learnt
    s = incident.world.scenario
    centres = s.grid.cell_centres_enu_m()
    seen = np.zeros(len(centres), dtype=bool)
    for track in flown:  # cells within half a swath of a flown track
        half_swath = float(np.median(track.alt_agl_m)) * np.tan(np.radians(0.5 * s.uav_team.camera_fov_deg))
        seen |= cKDTree(track.positions_enu_m).query(centres)[0] <= half_swath
    near = {name: float(c.heatmap.probability.ravel()[seen].sum()) for name, c in (("observed", observed),
                                                                                  ("prior", prior))}  # fmt: skip
    # "searched, not found": the walkers the UAVs passed over lose weight, so the map the patterns' centroid
    # datum and the risk model read holds less there (on this toy the UAV sees most of the area)
    assert near["observed"] < 0.7 * near["prior"], near
    assert observed.heatmap.probability.sum() == pytest.approx(1.0)


def test_the_world_at_a_later_sortie_starts_then(incident: Incident) -> None:
    w = incident.world
    later = world_at(w, 120.0)
    assert later.scenario.timing.search_start_s == w.scenario.timing.search_start_s + 120.0
    assert later.scenario.timing.search_end_s == pytest.approx(w.scenario.timing.search_end_s)
    assert later.heatmap.probability.sum() == pytest.approx(w.heatmap.probability.sum(), abs=0.05)
    # the anticipated searchers from then on, as the daemon's plans from at_utc count them
    expected = tracks_from(w.searcher_tracks, 120.0)
    assert len(later.searcher_tracks) == len(expected) and all(t.times_s[0] >= 0.0 for t in later.searcher_tracks)


def test_the_summary_has_the_contract_keys(runs: dict[str, PolicyRun]) -> None:
    result = json.loads(json.dumps(summarise([runs, runs], ["replan", "static", "patterns"], [1.0, 3.0]),
                                   default=float))  # fmt: skip
    assert result["incidents"] == 2 and result["replan_latency_s_median"] == 2.0
    names = [p["name"] for p in result["policies"]]
    assert names == ["replan", "static", "patterns"]
    for row in result["policies"]:
        assert {"name", "found_pct", "median_time_to_find_s", "mean_time_to_find_s"} <= set(row)
        assert row["found_pct"] == pytest.approx(runs[row["name"]].found_pct)
    assert result["ratios_replan_vs"]["static"]["ratio"] == pytest.approx(
        runs["replan"].found_pct / runs["static"].found_pct
    )
    for name in ("static", "patterns"):  # half of everyone found: the time, and replan's cut against it
        row = next(r for r in result["policies"] if r["name"] == name)
        assert row["median_time_to_find_all_s"] == half_found_s(runs[name].times_s, runs[name].found_fraction)
        cut = result["ratios_replan_vs"][name]
        expected = median_cut(runs["replan"].times_s, runs["replan"].found_fraction, runs[name].found_fraction)
        assert (cut["median_time_cut"], cut["median_time_cut_is_lower_bound"]) == expected


def test_the_summary_says_when_replan_has_found_what_another_policy_finds_by_the_end(
    runs: dict[str, PolicyRun],
) -> None:
    result = summarise([runs], ["replan", "static", "patterns"], [1.0])
    curves = result["found_pct_over_time"]
    assert curves["times_s"][0] == 0.0 and curves["times_s"][-1] == pytest.approx(float(runs["replan"].times_s[-1]))
    assert curves["replan"][-1] == pytest.approx(runs["replan"].found_pct, abs=1e-3)
    for name in ("static", "patterns"):
        at = result["ratios_replan_vs"][name]["replan_reaches_its_final_share_s"]
        final = runs[name].found_fraction[-1]
        if runs["replan"].found_fraction[-1] < final - 1e-12:
            assert at is None
            continue
        k = int(np.searchsorted(runs["replan"].times_s, at))
        assert runs["replan"].found_fraction[k] >= final - 1e-12
        assert k == 0 or runs["replan"].found_fraction[k - 1] < final - 1e-12  # the first time, not a later one


def test_times_to_find_of_a_known_curve() -> None:
    t = np.arange(0.0, 10.0, 1.0)
    found = np.r_[0.0, 0.0, 0.2, 0.2, 0.2, 0.4, 0.4, 0.4, 0.4, 0.4]  # half found at 2 s, half at 5 s
    out = times_to_find(t, found)
    assert out["median_time_to_find_s"] == 2.0
    assert out["mean_time_to_find_s"] == pytest.approx(3.5)
