"""One simulated incident of ``sar-gcs bench exercise``, flown sortie after sortie under each policy.

The incident: the planning world (walkers over the whole search), people from an evaluation model the planner
does not use (the hidden lost person: every one of them is a possible truth, so each policy's expected found
share is computed over all of them at once), and ground teams who walk as they really do (a deviation from
``[exercise] searchers``), which is also what their GPS tracks report.

A policy plans each sortie when the previous one has landed and the batteries are swapped:

* ``replan``: what the daemon plans a sortie with: the world with everything actually searched so far
  (the UAVs' flown tracks and the teams' real tracks up to the launch) as its ``observed``, so that ``pos``
  plans from the launch on particles of the hedged planning walkers reweighted by "searched, not found"
  (:func:`planner.pos_planner.pos_particles`, :func:`planner.belief_update.observed_belief`), its own seeds
  and the sortie's best pattern (below) scored together, the best optimised;
* ``static``: the first sortie's ``pos`` plan, flown again every sortie (the belief of the first plan reused:
  what a daemon that plans once from a static picture does);
* ``prior``: ``pos`` (seeded as ``replan``) from each launch time on with the prior belief
  (time moves on, the searchers' coverage still to come is anticipated, but nothing searched lowers it);
* ``patterns``: the classic pattern variant that scores best by POS on the same particles as ``replan``
  (the pattern a search manager reading our belief map would fly), its datum the centroid of the belief map
  at the launch (the daemon's planning heatmap: :func:`planner.context.planning_heatmap` with what was
  observed).

The first sortie is the same under ``replan``, ``static`` and ``prior`` (nothing has been searched at its
launch, so all three plan it alike): it is planned once, the daemon's way, and the ``patterns`` policy's
first sortie is the best pattern of that same planning (scored on the same particles). The policies then
differ only by what they do with what was searched, which is what the paired ratios compare.

The people are never planned on and the real teams are seen only through their tracks up to each launch. A
policy's sequence of plans does not depend on which person is the truth (no clues are simulated; the search
continuing is all it learns), so its found share is the expectation over the people of being found by the
end of the search; the expectation per person is :func:`planner.evaluate.judge`'s.
"""

from __future__ import annotations

import time
import zlib
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from gcs.config.evaluation import ANTICIPATED
from gcs.config.load import AppConfig
from gcs.planning.evaluation import evaluation_model
from gcs.planning.world import make_lost_person_model, planning_inputs, world_params
from planner.belief_update import Observed, Searched
from planner.context import PlanningContext, make_context
from planner.errors import NoFeasiblePathError, PlannerError
from planner.evaluate import DetectionParams, evaluation_times_s, judge, searcher_timed_track
from planner.evaluate_passes import moving_population, searcher_passes, uav_passes
from planner.lost_person import snapshot_times_s
from planner.params import PlannerParams
from planner.patterns import PATTERNS, PatternVariant, pattern_variants, plan_variant
from planner.plan import PlanResult, TimedTrack
from planner.pos_planner import TeamPos, plan_pos_search, pos_particles
from planner.searcher import deviated_searchers
from planner.sortie import fit_sorties
from planner.sortie_world import shifted_track, world_at
from planner.world import WorldModel, simulate_world

FloatArray = NDArray[np.float64]
POLICIES = ("replan", "static", "patterns", "prior")
Say = Callable[[str], None]


@dataclass(frozen=True)
class Sortie:
    """One sortie of a policy: when it launched (s since the search start), how it was planned (``label``),
    the wall time from its inputs to its plan (belief update and planning), and its flown tracks on the
    incident's clock."""

    offset_s: float
    label: str
    planning_time_s: float
    tracks: tuple[TimedTrack, ...]


@dataclass(frozen=True)
class PolicyRun:
    """A policy's sorties on one incident and the share of its people found over time."""

    policy: str
    sorties: tuple[Sortie, ...]
    times_s: FloatArray
    found_fraction: FloatArray

    @property
    def found_pct(self) -> float:
        return 100.0 * float(self.found_fraction[-1])


class Incident:
    """Everything about incident ``index`` that no policy changes (see the module docstring)."""

    def __init__(self, config: AppConfig, index: int) -> None:
        x = config.exercise
        lp = replace(config.scenario.lost_person, seed=config.scenario.lost_person.seed + index)
        self.config = replace(config, scenario=replace(config.scenario, lost_person=lp))
        self.index = index
        inputs = planning_inputs(self.config.scenario)
        model = make_lost_person_model(lp)
        self.world = simulate_world(inputs.scenario, model, world_params(lp, inputs.searchers),
                                    np.random.default_rng(lp.seed))  # fmt: skip
        s = self.world.scenario
        self.deviation = x.searchers[index % len(x.searchers)]
        self.real_searchers = self._real_searchers()
        e = config.evaluation
        self.detection = e.detection
        self.times_s = evaluation_times_s(s.timing.search_duration_s, e.detection)
        times = snapshot_times_s(s.timing.search_end_s, lp.snapshot_interval_s)
        people = evaluation_model(config).simulate(s.terrain, s.lkp_enu_m, e.people, times,
                                                   np.random.default_rng(e.seed + index))  # fmt: skip
        self.people = moving_population(people, s.timing.search_start_s, self.times_s)
        self.searcher_passes = searcher_passes(self.real_searchers, self.people, e.detection.searcher_radius_m)
        self.params = sortie_params(config.planner, config)
        self._first: dict[str, tuple[PlanResult, str, float]] = {}  # the shared first sortie, per policy kind

    def _real_searchers(self) -> list[TimedTrack]:
        s = self.world.scenario
        if self.deviation == ANTICIPATED:
            return [searcher_timed_track(t) for t in self.world.searcher_tracks]
        deviation = self.config.evaluation.searcher_deviations[self.deviation]
        tracks = deviated_searchers(s.terrain, s.sectors, self.config.scenario.searchers, deviation)
        return [searcher_timed_track(t) for t in tracks]

    # --- the belief ------------------------------------------------------------------------------------------
    def belief_detection(self) -> DetectionParams:
        """The planner's own detection model, as the belief update reads tracks with it (never the evaluator's)."""
        d = self.params.pos.detection
        return DetectionParams(camera_fov_deg=d.camera_fov_deg, uav_p_max=d.uav_p_max, uav_half_alt_m=d.uav_half_alt_m,
                               searcher_radius_m=d.searcher_radius_m, searcher_p=d.searcher_p)  # fmt: skip

    # --- one policy ------------------------------------------------------------------------------------------
    def run(self, policy: str, say: Say | None = None) -> PolicyRun:
        """Fly ``policy``'s sorties until ``max_sorties`` or the end of the search, and judge them."""
        x = self.config.exercise
        s = self.world.scenario
        flown: list[TimedTrack] = []
        sorties: list[Sortie] = []
        offset_s = 0.0
        for k in range(x.max_sorties):
            if offset_s >= s.timing.search_duration_s - 60.0:
                break
            if say:
                say(f"incident {self.index}: {policy} sortie {k + 1} at +{offset_s / 60:.0f} min")
            plan, label, planning_s = self._sortie(policy, k, flown, offset_s)
            tracks = tuple(shifted_track(p.timed_track(s.terrain), offset_s) for p in plan.uav_paths)
            flown.extend(tracks)
            sorties.append(Sortie(offset_s, label, planning_s, tracks))
            offset_s += _sortie_end_s(plan) + x.turnaround_s
        return PolicyRun(policy, tuple(sorties), self.times_s, self._found(flown))

    def _sortie(self, policy: str, k: int, flown: list[TimedTrack], offset_s: float) -> tuple[PlanResult, str, float]:
        """Sortie ``k``'s plan, label and planning time under ``policy``."""
        if k == 0:
            return self.first_sortie(policy)
        started = time.perf_counter()
        if policy == "static":
            plan, label = self.first_sortie(policy)[0], "static (first plan again)"
        else:
            rng = np.random.default_rng([self.config.planner_seed + self.index, k, zlib.crc32(policy.encode())])
            plan, label = self._plan(policy, flown, offset_s, rng)
        return plan, label, time.perf_counter() - started

    def first_sortie(self, policy: str) -> tuple[PlanResult, str, float]:
        """The first sortie's plan, label and planning time: ``patterns`` flies the best pattern and every
        other policy the ``pos`` plan of one planning at the search start (see the module docstring)."""
        if not self._first:
            rng = np.random.default_rng([self.config.planner_seed + self.index, 0, zlib.crc32(b"replan")])
            started = time.perf_counter()
            ctx, team, pattern, label = self._pattern_for(replace(self.world, observed=self.observed([], 0.0)), rng)
            pattern_s = time.perf_counter() - started
            plan, pos_label = self._pos(ctx, team, pattern, label, rng)
            self._first = {"patterns": (pattern, label, pattern_s),
                           "pos": (plan, pos_label, time.perf_counter() - started)}  # fmt: skip
        return self._first["patterns" if policy == "patterns" else "pos"]

    def observed(self, flown: list[TimedTrack], offset_s: float) -> Observed:
        """What the daemon knows at the launch ``offset_s`` after the search start: every UAV track flown and
        every team's real track up to then (read with the planner's own detection model), no clues."""
        s = self.world.scenario
        seen = [t.until(offset_s) for t in self.real_searchers]
        searched = Searched(tuple(flown), tuple(t for t in seen if t is not None), self.belief_detection(), offset_s)
        area = float(s.grid.n_cells) * s.grid.resolution_m**2
        return Observed(s.timing.search_start_s + offset_s, (searched,), (), area)

    def _plan(
        self, policy: str, flown: list[TimedTrack], offset_s: float, rng: np.random.Generator
    ) -> tuple[PlanResult, str]:
        if policy in ("static", "prior"):  # the prior belief, the clock moved on
            world = world_at(self.world, offset_s)
        else:  # the daemon's plan (gcs.planning.run.plan_world: the world and what was observed)
            world = replace(self.world, observed=self.observed(flown, offset_s))
        ctx, team, pattern, label = self._pattern_for(world, rng)
        if policy == "patterns":
            return pattern, label
        return self._pos(ctx, team, pattern, label, rng)

    def _pattern_for(
        self, world: WorldModel, rng: np.random.Generator
    ) -> tuple[PlanningContext, TeamPos, PlanResult, str]:
        """The planning context of ``world`` (with what was observed, its heatmap, and so the patterns'
        centroid datum, is the updated belief), its particles, and the best pattern on them."""
        ctx = make_context(world, self.params)
        team = TeamPos(ctx, pos_particles(ctx, rng))
        pattern, label = self._best_pattern(ctx, team, rng)
        return ctx, team, pattern, label

    def _pos(
        self, ctx: PlanningContext, team: TeamPos, pattern: PlanResult, label: str, rng: np.random.Generator
    ) -> tuple[PlanResult, str]:
        extra = [(label, [p.control_points_m for p in pattern.uav_paths])]
        plan = fit_sorties(ctx, lambda c: plan_pos_search(c, rng, particles=team.particles, extra_seeds=extra))
        return plan, f"pos (its own seeds and {label})"

    def _best_pattern(self, ctx: PlanningContext, team: TeamPos, rng: np.random.Generator) -> tuple[PlanResult, str]:
        x, datums = self.config.exercise, self.config.evaluation.patterns.datums
        best: tuple[float, PlanResult, str] | None = None
        for name in PATTERNS:
            for v in pattern_variants(ctx, name, x.pattern_altitudes_m, datums, x.pattern_aspects, (1,)):
                try:
                    plan = fit_sorties(ctx, _flying(v, rng))
                except PlannerError:
                    continue
                score = team.of([p.control_points_m for p in plan.uav_paths])
                if best is None or score > best[0]:
                    best = (score, plan, f"{v.name}@{v.alt_agl_m:g}m/{v.datum}")
        if best is None:
            raise NoFeasiblePathError("no classic pattern could be flown in this incident")
        return best[1], best[2]

    def _found(self, flown: list[TimedTrack]) -> FloatArray:
        uav = uav_passes(flown, self.people, self.detection.camera_fov_deg)
        found = judge(self.detection, self.times_s, self.people, [uav], self.searcher_passes)
        return np.asarray(found.found_fraction, dtype=np.float64)


def _flying(variant: PatternVariant, rng: np.random.Generator) -> Callable[[PlanningContext], PlanResult]:
    return lambda c: plan_variant(c, variant, rng)


def sortie_params(params: PlannerParams, config: AppConfig) -> PlannerParams:
    """``[planner]`` with the exercise's lighter optimiser time, particles and seeding time."""
    x = config.exercise
    return replace(
        params,
        adam=replace(params.adam, time_budget_s=x.planner_time_budget_s),
        pos=replace(params.pos, n_particles=x.planner_particles, seed_time_budget_s=x.planner_seed_time_budget_s),
    )


def _sortie_end_s(plan: PlanResult) -> float:
    """When the last UAV of ``plan`` lands, seconds after the sortie's start."""
    delays = {p.uav_id: p.launch_delay_s for p in plan.uav_paths}
    return max((delays.get(c.uav_id, 0.0) + c.sortie_time_s for c in plan.checks), default=0.0)
