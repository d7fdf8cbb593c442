"""``sar-gcs bench paper``: the paired interval, and a tiny end-to-end run of its per-seed function."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from gcs.bench.paired import bootstrap_ratio_ci, ratio_ci, ratio_of_means
from gcs.bench.paper import format_table
from gcs.bench.paper_seed import SeedResult, run_seed
from gcs.bench.paper_summary import summarise
from gcs.config.load import DEFAULT_SCENARIO, load_config
from planner.patterns import PATTERNS


def test_the_paired_interval_of_known_pairs_is_known() -> None:
    # a = 1, 2, 3 against b = 1: R = 2, residuals -1, 0, 1 (sd 1), se = 1 / sqrt(3), t(0.975, 2) = 4.3027
    lo, hi = ratio_ci([1.0, 2.0, 3.0], [1.0, 1.0, 1.0])  # type: ignore[misc]
    half = 4.302652729911275 / math.sqrt(3.0)
    assert (lo, hi) == pytest.approx((2.0 - half, 2.0 + half))
    # pairs exactly proportional: no spread in the ratio, so no width, whatever the spread of the scores
    assert ratio_ci([2.0, 4.0, 30.0], [1.0, 2.0, 15.0]) == pytest.approx((2.0, 2.0))
    assert ratio_ci([1.0], [1.0]) is None


def test_the_interval_contains_the_ratio_and_narrows_with_more_seeds() -> None:
    rng = np.random.default_rng(0)
    b = rng.uniform(20.0, 40.0, 40)
    a = 1.1 * b + rng.normal(0.0, 2.0, 40)
    widths = []
    for n in (5, 10, 20, 40):
        r = ratio_of_means(a[:n], b[:n])
        ci = ratio_ci(a[:n], b[:n])
        boot = bootstrap_ratio_ci(a[:n], b[:n])
        assert ci is not None and boot is not None
        assert ci[0] < r < ci[1] and boot[0] <= r <= boot[1]
        widths.append(ci[1] - ci[0])
    assert widths == sorted(widths, reverse=True)
    # the same spread over twice the seeds: narrower by about sqrt(2) (and the t quantile)
    x, y = [1.0, 2.0, 3.0, 2.5], [1.0, 1.0, 1.0, 1.0]
    one, two = ratio_ci(x, y), ratio_ci(x * 2, y * 2)
    assert one is not None and two is not None and two[1] - two[0] < (one[1] - one[0]) / math.sqrt(2.0)


def test_pairing_removes_what_both_methods_share_in_a_seed() -> None:
    # seed-to-seed swings shared by both methods do not widen the interval of their ratio
    b = np.array([10.0, 50.0, 20.0, 80.0, 30.0])
    a = 1.2 * b + np.array([0.5, -0.5, 0.3, -0.3, 0.0])
    ci = ratio_ci(a, b)
    assert ci is not None and ci[1] - ci[0] < 0.05


TOY = """
[scenario]
name = "toy"
search_start_s = 60.0
search_duration_s = 400.0

[area]
size_x_m = 200.0
size_y_m = 200.0
resolution_m = 10.0

[lost_person]
model = "dynamic"
lkp_enu_m = [100.0, 100.0]
walkers = 500

[lost_person.ring]
distance_quantiles_km = [0.05, 0.1, 0.15, 0.3]
mobile_time_scale_s = 1800.0

[planner]
time_budget_s = 0.2
max_iterations = 10

[evaluation]
people = 200
bound_people = 3000

[evaluation.patterns]
altitudes_m = [40.0, 80.0]
datums = ["lkp"]
aspects = [1.0]
star_sets = [1]

[evaluation.robustness]
people = ["agent", "other"]
detection = ["calibrated", "uncalibrated"]
searchers = ["anticipated", "late_slow"]

[[sectors]]
sector_id = "A"
polygon_enu_m = [[0.0, 0.0], [200.0, 0.0], [200.0, 200.0], [0.0, 200.0]]
entry_enu_m = [10.0, 10.0]
exit_enu_m = [190.0, 190.0]
searcher_count = 1
searcher_speed_m_s = 1.4

[[uav.vehicles]]
uav_id = "uav1"
start_enu_m = [10.0, 10.0]
end_enu_m = [190.0, 190.0]
path_length_budget_m = 700.0
"""


@pytest.fixture(scope="module")
def toy_results(tmp_path_factory: pytest.TempPathFactory) -> list[SeedResult]:
    path = tmp_path_factory.mktemp("toy") / "toy.toml"
    path.write_text(TOY)
    config = load_config(DEFAULT_SCENARIO, path)
    return [run_seed(config, seed) for seed in range(2)]


def test_a_tiny_bench_has_the_contract_keys_and_its_best_pattern_is_the_max_over_patterns(
    toy_results: list[SeedResult],
) -> None:
    result = summarise(toy_results, "pos")
    result = json.loads(json.dumps({"scenario": "toy", "risk_kind": "weighted", "evaluation_model": "agent", **result}))
    assert result["seeds"] == 2
    rows = {r["variant"]: r for r in result["scenarios"]}
    for r in result["scenarios"]:
        assert {"name", "variant", "risk_pct_of_no_uav", "pos", "found_pct", "mean_time_to_find_s",
                "planning_time_s", "flight_length_m"} <= set(r)  # fmt: skip
    assert {"no_uav", "manual", "rrt_star", "risk", "pos"} <= set(rows)
    patterns = [r for r in result["scenarios"] if r["name"] in PATTERNS]
    assert sorted(r["name"] for r in patterns) == sorted(PATTERNS)  # one row per pattern
    best = result["best_pattern"]
    assert set(best) == {"name", "variant", "found_pct"}
    assert best["found_pct"] == max(r["found_pct"] for r in patterns)
    assert rows[best["variant"]]["name"] == best["name"]
    method, pattern = rows["pos"]["found_pct_per_seed"], rows[best["variant"]]["found_pct_per_seed"]
    assert result["ratio_vs_best_pattern"] == pytest.approx(np.mean(method) / np.mean(pattern))
    lo, hi = result["ratio_ci95"]
    assert lo <= result["ratio_vs_best_pattern"] <= hi
    # patterns fly the whole budget (less the safety margin), like the planners
    assert all(r["flight_length_m"] > 0.9 * 700.0 for r in patterns)
    combos = {(c["combination"]["people"], c["combination"]["detection"], c["combination"]["searchers"])
              for c in result["robustness"]}  # fmt: skip
    assert len(combos) == len(result["robustness"]) == 2 * 2 * 2
    assert ("agent", "calibrated", "anticipated") in combos and ("ring", "uncalibrated", "late_slow") in combos
    for c in result["robustness"]:
        assert {"combination", "best_pattern", "ratio_vs_best_pattern", "ratio_ci95", "method_found_pct"} <= set(c)
        assert c["best_pattern"]["found_pct"] == max(p["found_pct"] for p in c["patterns"].values())
    assert result["robustness"][0]["ratio_vs_best_pattern"] == result["ratio_vs_best_pattern"]
    assert sum(result["variants_flown"].values()) + len(result["variants_left_out"]) == 4 * 2  # 2 altitudes each
    versus = result["methods_vs_best_pattern"]
    assert set(versus) == {"no_uav", "manual", "rrt_star", "risk", "pos"}
    assert versus["pos"]["ratio_vs_best_pattern"] == result["ratio_vs_best_pattern"]
    assert "best pattern (in hindsight)" in format_table(result)


def test_the_combinations_judge_the_same_plans_differently(toy_results: list[SeedResult]) -> None:
    plan = next(p for p in toy_results[0].plans if p.name == "parallel_track")
    calibrated = plan.scores["agent", "calibrated", "anticipated"]
    uncalibrated = plan.scores["agent", "uncalibrated", "anticipated"]
    late = plan.scores["agent", "calibrated", "late_slow"]
    assert uncalibrated["found_by_uav_pct"] != calibrated["found_by_uav_pct"]
    assert late["found_pct"] < calibrated["found_pct"]  # searchers who set off late find fewer in the window
    no_uav = next(p for p in toy_results[0].plans if p.name == "no_uav")
    assert no_uav.scores["agent", "calibrated", "anticipated"]["found_by_uav_pct"] == 0.0


def test_the_bound_is_written_and_lies_above_the_best_pattern_and_at_the_no_uav_row(
    toy_results: list[SeedResult],
) -> None:
    result = json.loads(json.dumps(summarise(toy_results, "pos")))
    bound = result["bound"]
    assert {"belief_found_pct", "known_model_found_pct", "no_uav_found_pct", "cell_m", "effort_alt_agl_m",
            "ratio_belief_vs_best_pattern", "ratio_known_model_vs_best_pattern"} <= set(bound)  # fmt: skip
    rows = {r["variant"]: r for r in result["scenarios"]}
    best = result["best_pattern"]["found_pct"]
    # knowing the judgement's own model, the optimal allocation of the same effort finds at least what the
    # best pattern does (a small tolerance: it is allocated on people standing still, at one instant)
    assert bound["known_model_found_pct"] >= best - 1.0
    assert bound["ratio_known_model_vs_best_pattern"] == pytest.approx(bound["known_model_found_pct"] / best)
    # the searchers alone, judged the same way, are the no_uav row
    assert bound["no_uav_found_pct"] == pytest.approx(rows["no_uav"]["found_pct"], abs=1e-6)
    assert bound["no_uav_found_pct"] < bound["belief_found_pct"] <= 100.0
    assert "upper bound on any plan" in format_table({"scenario": "toy", "risk_kind": "weighted", **result})
