"""Planning: the one compute entry point the CLI, the benchmarks and the daemon call.

``plan_scenario`` simulates the world the planner needs (the lost person only up to the end of the UAV
flights, the searchers over the whole search), plans with the requested method and returns the typed
:class:`~gcs.planning.types.PlanOutcome`. Every parameter comes in explicitly; nothing is read from disk and
nothing is serialised here (``gcs.outputs.plan_geojson.plan_document`` builds ``plan.geojson`` afterwards).
"""

from __future__ import annotations

import hashlib
import threading
import time
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from gcs.errors import ConfigError
from gcs.planning.types import METHODS, PlanningInputs, PlanOutcome, PlanRequest, StageProgress, StopFn
from gcs.planning.world import make_lost_person_model, world_params
from planner.baselines import plan_manual, plan_no_uav, plan_rrt_star
from planner.context import PlanningContext, make_context
from planner.errors import InfeasibleRequestError
from planner.params import PlannerParams
from planner.patterns import PATTERNS, plan_pattern
from planner.pipeline import plan_search
from planner.plan import PlanResult
from planner.pos_planner import plan_pos_search
from planner.scenario import Scenario
from planner.searcher import SearcherTrack
from planner.sortie import fit_sorties, with_sortie_budgets
from planner.world import WorldModel, simulate_world

FloatArray = NDArray[np.float64]


def select_uavs(scenario: Scenario, request: PlanRequest) -> Scenario:
    """The scenario restricted to the requested UAVs, with the budget override applied (never beyond what a
    vehicle's air time allows in the wind: :func:`planner.sortie.with_sortie_budgets`)."""
    uavs = scenario.uav_team.uavs
    if request.uav_ids is not None:
        known = {u.uav_id for u in uavs}
        unknown = [u for u in request.uav_ids if u not in known]
        if unknown:
            raise ConfigError("uav_ids", f"unknown UAV(s) {unknown}; known: {sorted(known)}")
        uavs = tuple(u for u in uavs if u.uav_id in request.uav_ids)
    if request.budget_m is not None:
        uavs = tuple(replace(u, path_length_budget_m=float(request.budget_m)) for u in uavs)
    chosen = replace(scenario, uav_team=replace(scenario.uav_team, uavs=uavs))
    return with_sortie_budgets(chosen) if request.budget_m is not None else chosen


def plan_world(
    inputs: PlanningInputs,
    progress: StageProgress | None = None,
    searcher_tracks: tuple[SearcherTrack, ...] | None = None,
) -> WorldModel:
    """The world as far as planning needs it: people until the last UAV lands, searchers for the whole search;
    with ``inputs.observed``, the UAVs fly from its ``at_s`` (and the world carries what was observed)."""
    scenario, lost_person = inputs.scenario, inputs.lost_person
    flight_s = max((u.path_length_budget_m / u.speed_m_s for u in scenario.uav_team.uavs), default=0.0)
    start_s = scenario.timing.search_start_s if inputs.observed is None else inputs.observed.at_s
    horizon_s = start_s + flight_s + lost_person.snapshot_interval_s
    model = make_lost_person_model(lost_person)
    params = world_params(lost_person, inputs.searchers)
    rng = np.random.default_rng(lost_person.seed)
    world = simulate_world(scenario, model, params, rng, progress, searcher_tracks, horizon_s=horizon_s)
    return world if inputs.observed is None else replace(world, observed=inputs.observed)


def plan_scenario(
    inputs: PlanningInputs,
    request: PlanRequest,
    params: PlannerParams,
    should_stop: StopFn | None = None,
    progress: StageProgress | None = None,
    searchers: SearcherCache | None = None,
    warm_start: list[FloatArray] | None = None,
) -> PlanOutcome:
    """Simulate the world, then plan ``request`` with ``params`` (``request.time_limit_s`` overrides their
    optimiser time budget). ``planning_time_s`` of the outcome is the wall-clock time of all of it. ``searchers``
    keeps the simulated searcher tracks of earlier plans of the same sectors and terrain; ``warm_start``: an
    earlier plan's control polygons, the ``pos`` planner's only seed while they pass every check."""
    t0 = time.perf_counter()
    if request.time_limit_s is not None:
        params = replace(params, adam=replace(params.adam, time_budget_s=float(request.time_limit_s)))
    inputs = replace(inputs, scenario=select_uavs(inputs.scenario, request))
    key = searchers.key(inputs) if searchers is not None else None
    held = searchers.get(key) if searchers is not None and key is not None else None
    world = plan_world(inputs, progress, held)
    if searchers is not None and key is not None and held is None:
        searchers.put(key, world.searcher_tracks)
    if progress:
        progress("planning context", 0.0)
    ctx = make_context(world, params)
    result = run_method(
        ctx, request.method, np.random.default_rng(request.seed), should_stop, progress, warm_start=warm_start
    )
    return PlanOutcome(result, ctx, request.seed, time.perf_counter() - t0)


class SearcherCache:
    """The last few incidents' simulated searcher tracks, by what they depend on (the sectors, the terrain, the
    searcher parameters): replans of one incident simulate its searchers once. Thread-safe."""

    def __init__(self, size: int = 4) -> None:
        self.size = size
        self._lock = threading.Lock()
        self._held: dict[str, tuple[SearcherTrack, ...]] = {}

    @staticmethod
    def key(inputs: PlanningInputs) -> str | None:
        s = inputs.scenario
        h = hashlib.sha256(repr((inputs.searchers, s.grid)).encode())
        h.update(np.ascontiguousarray(s.terrain.elevation_amsl_m).tobytes())
        for sector in s.sectors:
            h.update(repr((sector.sector_id, sector.searcher_count, sector.searcher_speed_m_s)).encode())
            h.update(repr(sector.lanes_per_searcher).encode())
            for a in (sector.polygon_enu_m, sector.entry_enu_m, sector.exit_enu_m):
                h.update(np.ascontiguousarray(a).tobytes())
        return h.hexdigest()

    def get(self, key: str) -> tuple[SearcherTrack, ...] | None:
        with self._lock:
            return self._held.get(key)

    def put(self, key: str, tracks: tuple[SearcherTrack, ...]) -> None:
        with self._lock:
            self._held[key] = tracks
            while len(self._held) > self.size:
                self._held.pop(next(iter(self._held)))


@dataclass(frozen=True, slots=True)
class ScenarioPlanner:
    """:func:`plan_scenario` with fixed planner parameters (the daemon's ``[planner]``): a
    :class:`~gcs.planning.types.Planner`. It keeps the searcher tracks it simulated (:class:`SearcherCache`)."""

    params: PlannerParams
    searchers: SearcherCache = field(default_factory=SearcherCache, compare=False)
    warm: bool = False  # start each pos plan from the last one of the same scenario and vehicles (replans)
    _last: dict[tuple[str, tuple[str, ...]], list[FloatArray]] = field(default_factory=dict, compare=False)

    def plan(
        self,
        inputs: PlanningInputs,
        request: PlanRequest,
        should_stop: StopFn | None = None,
        progress: StageProgress | None = None,
    ) -> PlanOutcome:
        if not self.warm or request.method != "pos":
            return plan_scenario(inputs, request, self.params, should_stop, progress, self.searchers)
        key = (inputs.scenario.name, request.uav_ids or tuple(u.uav_id for u in inputs.scenario.uav_team.uavs))
        outcome = plan_scenario(
            inputs, request, self.params, should_stop, progress, self.searchers, self._last.get(key)
        )
        self._last[key] = [p.control_points_m for p in outcome.result.uav_paths]
        return outcome


def run_method(
    ctx: PlanningContext,
    method: str,
    rng: np.random.Generator,
    should_stop: StopFn | None = None,
    progress: StageProgress | None = None,
    lengths_m: dict[str, float] | None = None,
    warm_start: list[FloatArray] | None = None,
) -> PlanResult:
    """One of ``METHODS`` on a prepared context (``lengths_m`` sets the patterns' flight lengths; they fly at
        ``[planner] lawnmower_alt_agl_m`` from the LKP), planned again with shorter budgets while a sortie
    outlasts its air time (:func:`planner.sortie.fit_sorties`)."""
    _refuse_turn_radius(ctx, method)
    return fit_sorties(ctx, lambda c: _run_once(c, method, rng, should_stop, progress, lengths_m, warm_start))


FIXED_WING_METHODS = ("no_uav", "parallel_track", "pos")  # the methods that fly a minimum turn radius


def _refuse_turn_radius(ctx: PlanningContext, method: str) -> None:
    for u in ctx.world.scenario.uav_team.uavs:
        if u.limits.min_turn_radius_m > 0 and method not in FIXED_WING_METHODS:
            raise InfeasibleRequestError(
                "method",
                f"UAV {u.uav_id!r} turns no tighter than {u.limits.min_turn_radius_m:g} m (fixed-wing); method "
                f"{method!r} cannot plan such turns yet: use one of {list(FIXED_WING_METHODS)}",
            )


def _run_once(
    ctx: PlanningContext,
    method: str,
    rng: np.random.Generator,
    should_stop: StopFn | None,
    progress: StageProgress | None,
    lengths_m: dict[str, float] | None,
    warm_start: list[FloatArray] | None = None,
) -> PlanResult:
    if method == "risk":
        return plan_search(ctx.world, ctx.params, rng, should_stop, progress, context=ctx)[0]
    if method == "pos":
        return plan_pos_search(ctx, rng, should_stop, progress, warm_start=warm_start)
    if method in PATTERNS:
        return plan_pattern(ctx, method, ctx.params.lawnmower_alt_agl_m, rng, lengths_m=lengths_m)
    if method == "no_uav":
        return plan_no_uav(ctx)
    if method == "manual":
        return plan_manual(ctx, rng)
    if method == "rrt_star":
        return plan_rrt_star(ctx, rng)
    raise ConfigError("method", f"must be one of {list(METHODS)}, got {method!r}")
