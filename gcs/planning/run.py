"""Planning from configuration: the one entry point the CLI, the benchmarks and the daemon call.

``plan_scenario`` simulates the world the planner needs (the lost person only up to the end of the UAV
flights, the searchers over the whole search), plans with the requested method and returns the plan as
the documented ``plan.geojson`` document together with the numbers and objects behind it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from gcs.config.load import load_config
from gcs.config.scenario import ScenarioConfig
from gcs.errors import ConfigError
from gcs.outputs.plan_geojson import plan_geojson
from gcs.planning.world import make_lost_person_model, world_params
from planner.baselines import BASELINES, plan_lawnmower, plan_manual, plan_no_uav, plan_rrt_star
from planner.context import PlanningContext, make_context
from planner.params import PlannerParams
from planner.pipeline import plan_search
from planner.plan import PlanResult
from planner.scenario import Scenario, UavTeam
from planner.terrain import Terrain
from planner.world import WorldModel, simulate_world

StopFn = Callable[[], bool]
StageProgress = Callable[[str, float], None]
METHODS = ("risk", *BASELINES)


@dataclass(frozen=True, slots=True)
class PlanRequest:
    """What to plan: which UAVs (None = all), a per-UAV budget override, seeds, a time limit, a method."""

    uav_ids: tuple[str, ...] | None = None
    budget_m: float | None = None
    seed: int = 0
    time_limit_s: float | None = None
    method: str = "risk"

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ConfigError("method", f"must be one of {list(METHODS)}, got {self.method!r}")
        if self.budget_m is not None and not (np.isfinite(self.budget_m) and self.budget_m > 0):
            raise ConfigError("budget_m", f"must be a positive number of metres, got {self.budget_m!r}")
        if self.time_limit_s is not None and not (np.isfinite(self.time_limit_s) and self.time_limit_s > 0):
            raise ConfigError("time_limit_s", f"must be a positive number of seconds, got {self.time_limit_s!r}")


@dataclass(frozen=True)
class PlanOutcome:
    """A finished plan: the ``plan.geojson`` document and what it was made from."""

    geojson: dict[str, Any]
    result: PlanResult
    context: PlanningContext
    world: WorldModel
    planning_time_s: float

    @property
    def risk_pct_of_no_uav(self) -> float:
        return self.result.risk_pct_of_no_uav

    @property
    def stopped_early(self) -> bool:
        return self.result.stopped_early

    @property
    def terrain(self) -> Terrain:
        return self.world.scenario.terrain


def select_uavs(scenario: Scenario, request: PlanRequest) -> Scenario:
    """The scenario restricted to the requested UAVs, with the budget override applied."""
    uavs = scenario.uav_team.uavs
    if request.uav_ids is not None:
        known = {u.uav_id for u in uavs}
        unknown = [u for u in request.uav_ids if u not in known]
        if unknown:
            raise ConfigError("uav_ids", f"unknown UAV(s) {unknown}; known: {sorted(known)}")
        uavs = tuple(u for u in uavs if u.uav_id in request.uav_ids)
    if request.budget_m is not None:
        uavs = tuple(replace(u, path_length_budget_m=float(request.budget_m)) for u in uavs)
    return replace(scenario, uav_team=replace(scenario.uav_team, uavs=uavs))


def plan_world(
    cfg: ScenarioConfig, scenario: Scenario, params: PlannerParams, progress: StageProgress | None
) -> WorldModel:
    """The world as far as planning needs it: people until the last UAV lands, searchers for the whole search."""
    team: UavTeam = scenario.uav_team
    flight_s = max((u.path_length_budget_m / u.speed_m_s for u in team.uavs), default=0.0)
    horizon = scenario.timing.search_start_s + flight_s + cfg.lost_person.snapshot_interval_s
    model = make_lost_person_model(cfg.lost_person)
    rng = np.random.default_rng(cfg.lost_person.seed)
    return simulate_world(scenario, model, world_params(cfg), rng, progress, horizon_s=horizon)


def plan_scenario(
    cfg: ScenarioConfig,
    scenario: Scenario,
    request: PlanRequest,
    should_stop: StopFn | None = None,
    progress: StageProgress | None = None,
    planner: PlannerParams | None = None,
) -> PlanOutcome:
    """Simulate, plan with ``request.method`` and build the ``plan.geojson`` document."""
    t0 = time.perf_counter()
    params = planner if planner is not None else load_config().planner
    if request.time_limit_s is not None:
        params = replace(params, adam=replace(params.adam, time_budget_s=float(request.time_limit_s)))
    scenario = select_uavs(scenario, request)
    world = plan_world(cfg, scenario, params, progress)
    if progress:
        progress("planning context", 0.0)
    ctx = make_context(world, params)
    result = run_method(ctx, request.method, np.random.default_rng(request.seed), should_stop, progress)
    elapsed = time.perf_counter() - t0
    props = {
        "risk": result.risk,
        "risk_pct_of_no_uav": result.risk_pct_of_no_uav,
        "planning_time_s": elapsed,
        "seed": request.seed,
        "method": result.method,
        "stopped_early": result.stopped_early,
        "risk_kind": params.risk.kind,
    }
    document = plan_geojson(scenario, list(result.uav_paths), world.searcher_tracks, props)
    return PlanOutcome(document, result, ctx, world, elapsed)


def run_method(
    ctx: PlanningContext,
    method: str,
    rng: np.random.Generator,
    should_stop: StopFn | None = None,
    progress: StageProgress | None = None,
    lengths_m: dict[str, float] | None = None,
) -> PlanResult:
    """One of ``METHODS`` on a prepared context (``lengths_m`` sets the lawnmower's flight lengths)."""
    if method == "risk":
        return plan_search(ctx.world, ctx.params, rng, should_stop, progress, context=ctx)[0]
    if method == "no_uav":
        return plan_no_uav(ctx)
    if method == "manual":
        return plan_manual(ctx, rng)
    if method == "rrt_star":
        return plan_rrt_star(ctx, rng)
    budgets = {u.uav_id: u.path_length_budget_m for u in ctx.world.scenario.uav_team.uavs}
    return plan_lawnmower(ctx, rng, lengths_m if lengths_m is not None else budgets)
