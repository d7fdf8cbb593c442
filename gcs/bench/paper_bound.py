"""The upper bound of ``sar-gcs bench paper``: what the optimal allocation of the team's search effort could find
(:mod:`planner.search_bound`), judged on the headline combination's people and searchers.

Per seed, three figures, all judged on the headline people with the searchers' hazard from the bench's own
searcher passes (so the searchers-only figure is the ``no_uav`` row's found %):

* ``belief_found_pct``: effort allocated on the planning belief (the world's walkers hedged as the POS planner's
  particles are, :func:`planner.pos_planner.pos_particles`);
* ``known_model_found_pct``: effort allocated on ``[evaluation] bound_people`` people drawn afresh from the
  headline evaluation model (its own seed), as if the planner knew the judgement's lost-person model;
* ``no_uav_found_pct``: no effort, the searchers only.

The allocation belief is taken at the middle of the UAVs' flight window, weighted by what the anticipated
searchers leave unfound (their passes counted by the evaluation's rule); effort can go only where a UAV over the
area could look. See docs/benchmarks.md, "An upper bound on any plan".
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gcs.config.evaluation import ANTICIPATED
from gcs.planning.evaluation import EvaluationBench, simulate_people
from planner.evaluate_passes import hazard_per_person, searcher_hazard_per_person
from planner.lost_person import WalkerTracks
from planner.pos import hedge_tracks
from planner.search_bound import allocation_bound, best_effort_altitude, team_effort
from planner.world import WorldModel

FloatArray = NDArray[np.float64]
BOUND_SEED_OFFSET = 15485863  # the known-model draw's seed: [evaluation] seed + bench seed + this
KEYS = ("belief_found_pct", "known_model_found_pct", "no_uav_found_pct")


@dataclass(frozen=True, slots=True)
class Judged:
    """The headline people at the allocation instant and the hazard the headline searchers put on them."""

    xy_m: FloatArray
    searcher_hazard: FloatArray


def seed_bound(bench: EvaluationBench, seed: int) -> dict[str, float]:
    """The bound's figures for bench seed ``seed`` (found % of the headline people, the allocations' areas, the
    effort), from the world and the people of ``bench``."""
    e = bench.config.evaluation
    team = bench.world.scenario.uav_team
    alt_m, effort = best_team_effort(bench)
    t_mid_s = 0.5 * max((u.path_length_budget_m / u.speed_m_s for u in team.uavs), default=0.0)
    judged = judged_people(bench, t_mid_s)
    extent = _reachable_extent(bench.world)
    allocations = {
        "belief": belief_allocation(bench, seed, t_mid_s),
        "known_model": known_model_allocation(bench, seed, t_mid_s),
    }
    out = {"cell_m": e.bound_cell_m, "effort_alt_agl_m": alt_m, "effort_hazard_m2": effort}
    for name, (xy, weight) in allocations.items():
        b = allocation_bound(xy, weight, judged.xy_m, judged.searcher_hazard, effort, e.bound_cell_m, extent)
        out[f"{name}_found_pct"] = 100.0 * b.found_fraction
        out[f"{name}_area_m2"] = b.covered_area_m2
    xy, weight = allocations["belief"]
    none = allocation_bound(xy, weight, judged.xy_m, judged.searcher_hazard, 0.0, e.bound_cell_m, extent)
    out["no_uav_found_pct"] = 100.0 * none.found_fraction
    return out


def best_team_effort(bench: EvaluationBench) -> tuple[float, float]:
    """The height in the UAV band where a metre of path lays down the most hazard-area under the headline
    detection curve, and the team's effort there (every UAV's whole budget), hazard x m^2."""
    team = bench.world.scenario.uav_team
    curve = bench.config.evaluation.detection_named(bench.combinations[0][1]).uav_detection_probability
    alt_m = best_effort_altitude(team.alt_min_agl_m, team.alt_max_agl_m, team.camera_fov_deg, curve)
    return alt_m, team_effort([u.path_length_budget_m for u in team.uavs], alt_m, team.camera_fov_deg, curve)


def judged_people(bench: EvaluationBench, t_mid_s: float) -> Judged:
    """The headline population at the evaluation step nearest ``t_mid_s`` (since the search start), and its
    searchers' hazard over the whole search."""
    people, detection, searchers = bench.combinations[0]
    population = bench.populations[people]
    params = bench.config.evaluation.detection_named(detection)
    step = int(np.argmin(np.abs(bench.times_s - t_mid_s)))
    n = population.n_people
    xy = population.at(np.asarray([step]), np.arange(n))[0]
    passes = bench.searcher_passes[people, searchers]
    return Judged(xy, hazard_per_person(passes, n, params.uav_detection_probability, params.searcher_p))


def belief_allocation(bench: EvaluationBench, seed: int, t_mid_s: float) -> tuple[FloatArray, FloatArray]:
    """The planning belief: every walker, hedged as the POS planner's particles are, weighted by what the
    anticipated searchers, with the planner's searcher radius and probability, leave unfound."""
    config, world = bench.config, bench.world
    rng = np.random.default_rng([config.planner_seed + seed, zlib.crc32(b"bound")])
    walkers = hedge_tracks(world.walkers, world.scenario.lkp_enu_m, config.planner.isotropic_weight, rng)
    d = config.planner.pos.detection
    return _weighted_snapshot(bench, walkers, d.searcher_radius_m, d.searcher_p, t_mid_s)


def known_model_allocation(bench: EvaluationBench, seed: int, t_mid_s: float) -> tuple[FloatArray, FloatArray]:
    """``bound_people`` people of the headline evaluation model, drawn apart from those judged, weighted by
    what the anticipated searchers, with the evaluation's searcher radius and probability, leave unfound."""
    e = bench.config.evaluation
    seed_people = e.seed + seed + BOUND_SEED_OFFSET
    people = simulate_people(bench.config, bench.world, seed_people, e.lost_person_model, e.bound_people)
    d = e.detection
    return _weighted_snapshot(bench, people, d.searcher_radius_m, d.searcher_p, t_mid_s)


def _weighted_snapshot(
    bench: EvaluationBench, walkers: WalkerTracks, radius_m: float, searcher_p: float, t_mid_s: float
) -> tuple[FloatArray, FloatArray]:
    """Where ``walkers`` are at ``t_mid_s`` (since the search start), and what the anticipated searchers'
    passes (the evaluation's rule) leave of each."""
    start_s = bench.world.scenario.timing.search_start_s
    tracks = bench.searchers[ANTICIPATED]
    hazard = searcher_hazard_per_person(tracks, walkers, start_s, bench.times_s, radius_m, searcher_p)
    return walkers.positions_at(start_s + t_mid_s), np.exp(-hazard)


def _reachable_extent(world: WorldModel) -> tuple[float, float, float, float]:
    """Where any UAV footprint can reach: the area grown by the widest footprint's radius (at the band's top)."""
    team = world.scenario.uav_team
    r = team.alt_max_agl_m * math.tan(math.radians(team.camera_fov_deg) / 2.0)
    x_min, x_max, y_min, y_max = world.scenario.grid.extent_m
    return x_min - r, x_max + r, y_min - r, y_max + r


def summarise_bound(per_seed: list[dict[str, float]], best_pattern_found_pct: float) -> dict[str, Any]:
    """Means over seeds, the ratios of the bounds to the best pattern's mean found %, and the per-seed values."""
    mean = {k: float(np.mean([b[k] for b in per_seed])) for k in per_seed[0]}
    ratio = (lambda v: v / best_pattern_found_pct) if best_pattern_found_pct > 0 else (lambda _v: float("nan"))
    return {
        **{k: mean[k] for k in KEYS},
        "cell_m": mean["cell_m"],
        "effort_alt_agl_m": mean["effort_alt_agl_m"],
        "ratio_belief_vs_best_pattern": ratio(mean["belief_found_pct"]),
        "ratio_known_model_vs_best_pattern": ratio(mean["known_model_found_pct"]),
        "effort_hazard_m2": mean["effort_hazard_m2"],
        "belief_area_m2": mean["belief_area_m2"],
        "known_model_area_m2": mean["known_model_area_m2"],
        **{f"{k}_per_seed": [b[k] for b in per_seed] for k in KEYS},
    }
