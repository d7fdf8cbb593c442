"""One seed of ``sar-gcs bench paper``: a new world, every method and every pattern variant planned on it, each
judged on the same evaluation people under every robustness combination, and the upper bound on what any plan
could find there (:mod:`gcs.bench.paper_bound`).

Every plan gets its own random stream (from the seed and its label), so adding a variant changes no other plan.
Patterns fly the UAVs' whole budgets, as the planners do; a variant that cannot be flown in this world
(:class:`planner.errors.PlannerError`) is left out of this seed.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from gcs.bench.paper_bound import seed_bound
from gcs.config.load import AppConfig
from gcs.planning.evaluation import Combination, EvaluationBench
from gcs.planning.run import plan_world, run_method
from gcs.planning.world import planning_inputs
from planner.context import PlanningContext, make_context
from planner.errors import PlannerError
from planner.evaluate import Evaluation
from planner.patterns import PATTERNS, PatternVariant, pattern_variants, plan_variant
from planner.pipeline import paths_risk
from planner.plan import PlanResult
from planner.sortie import fit_sorties

FloatArray = NDArray[np.float64]
METHOD_ORDER = ("no_uav", "manual", "rrt_star", "risk", "pos")
SCORE_KEYS = ("found_pct", "found_by_uav_pct", "mean_time_to_find_s", "expected_time_to_find_s", "pos")
Progress = Callable[[str, float], None]


@dataclass(frozen=True)
class PlanScores:
    """One plan of one seed: ``name`` (method or pattern), ``variant`` (its description), what the plan is
    (``plan``: risk %, the other risk %, planning time, flight length), its scores under every combination
    and, for the headline combination, its found and belief-POS curves."""

    name: str
    variant: str
    plan: dict[str, float]
    scores: dict[Combination, dict[str, float]]
    found_curve: FloatArray
    pos_curve: FloatArray


@dataclass(frozen=True)
class SeedResult:
    seed: int
    times_s: FloatArray
    headline: Combination
    plans: list[PlanScores]
    bound: dict[str, float]  # the upper bound on any plan (gcs.bench.paper_bound.seed_bound)


def describe(v: PatternVariant) -> str:
    """``parallel_track/lkp@60m aspect 1``, ``sector_search/centroid@40m 2 stars``, ``lawnmower@60m``."""
    alt = f"@{v.alt_agl_m:g}m"
    if v.name == "lawnmower":
        return f"lawnmower{alt}"
    text = f"{v.name}/{v.datum}{alt}"
    if v.name == "parallel_track":
        return f"{text} aspect {v.aspect:g}"
    if v.name == "sector_search":
        return f"{text} {v.star_sets} star{'s' if v.star_sets > 1 else ''}"
    return text


def seed_config(config: AppConfig, seed: int) -> AppConfig:
    """``config`` with the lost person's seed moved on by ``seed`` (a new world)."""
    lp = replace(config.scenario.lost_person, seed=config.scenario.lost_person.seed + seed)
    return replace(config, scenario=replace(config.scenario, lost_person=lp))


def variants(config: AppConfig, ctx: PlanningContext) -> list[PatternVariant]:
    sweep = config.evaluation.patterns
    return [
        v
        for name in PATTERNS
        for v in pattern_variants(ctx, name, sweep.altitudes_m, sweep.datums, sweep.aspects, sweep.star_sets)
    ]


def run_seed(config: AppConfig, seed: int, methods: tuple[str, ...] = METHOD_ORDER,
             progress: Progress | None = None) -> SeedResult:  # fmt: skip
    """Plan ``methods`` and every pattern variant on seed ``seed``'s world and judge them all."""
    say = progress or (lambda _text, _f: None)
    config = seed_config(config, seed)
    say(f"seed {seed}: world", 0.0)
    world = plan_world(planning_inputs(config.scenario))
    ctx = make_context(world, config.planner)
    other = "paper" if config.planner.risk.kind == "weighted" else "weighted"
    ctx_other = make_context(world, replace(config.planner, risk=replace(config.planner.risk, kind=other)))
    say(f"seed {seed}: evaluation people and searchers", 0.0)
    bench = EvaluationBench(config, world, seed)
    say(f"seed {seed}: upper bound on any plan", 0.0)
    bound = seed_bound(bench, seed)
    jobs: list[tuple[str, str, PatternVariant | None]] = [(m, m, None) for m in methods]
    jobs += [(v.name, describe(v), v) for v in variants(config, ctx)]
    plans = []
    for name, label, variant in jobs:
        say(f"seed {seed}: {label}", 0.0)
        rng = np.random.default_rng([config.planner_seed + seed, zlib.crc32(label.encode())])
        try:
            plan = run_method(ctx, name, rng) if variant is None else fit_sorties(ctx, _flying(variant, rng))
        except PlannerError:
            if variant is None:
                raise
            continue  # this variant cannot be flown in this world
        plans.append(_scores(name, label, plan, bench.judge(plan), bench.combinations[0], ctx_other, other))
    return SeedResult(seed, bench.times_s, bench.combinations[0], plans, bound)


def _flying(variant: PatternVariant, rng: np.random.Generator) -> Callable[[PlanningContext], PlanResult]:
    return lambda c: plan_variant(c, variant, rng)


def _scores(
    name: str,
    label: str,
    plan: PlanResult,
    judged: dict[Combination, Evaluation],
    headline: Combination,
    ctx_other: PlanningContext,
    other: str,
) -> PlanScores:
    cps = [p.control_points_m for p in plan.uav_paths]
    row = {
        "risk_pct_of_no_uav": plan.risk_pct_of_no_uav,
        f"{other}_risk_pct_of_no_uav": 100.0 * paths_risk(ctx_other, cps) / ctx_other.risk_model.no_uav_risk,
        "planning_time_s": plan.planning_time_s,
        "flight_length_m": float(sum(c.length_m for c in plan.checks)),
    }
    scores = {c: {k: float(getattr(ev, k)) for k in SCORE_KEYS} for c, ev in judged.items()}
    head = judged[headline]
    return PlanScores(name, label, row, scores, head.found_fraction, head.pos_over_time)
