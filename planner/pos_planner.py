"""The POS planner (method ``pos``): maximise the probability of finding the moving lost person.

1. Particles: a subset of the planning model's walkers over the flight window, with the anticipated
   searchers' hazard on each (:func:`planner.pos.make_particles`).
2. Seeds: the belief-shaped parallel tracks (:mod:`planner.pattern_belief`: lanes over the densest part of
   the belief), the classic patterns (parallel track from the LKP and from the belief's centroid, expanding
   squares) and the orienteering routes, at each of ``pos.seed_altitudes_m`` (highest effort rate first); each
   is scored by POS and the best is kept.
3. Adam on ``1 - POS`` (with the smoothing, turn, budget and no-fly terms of
   :func:`planner.pipeline.make_objective`), keeping the best iterate that passes every exact check.
4. The result never scores below its best seed by POS, and the optimised plan is kept only if it also beats
   the seed on a second, independent draw of particles (``pos.holdout``): otherwise the seed is returned.

A team with a turn radius (fixed-wing) is seeded by the parallel track only (its lanes joined by Dubins turns)
and gets the best seed: the optimiser's C1 chains cannot keep a turn radius yet.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

import numpy as np
import torch
from numpy.typing import NDArray

from planner import chain as chain_ops
from planner.belief_update import observed_belief
from planner.chain import Chain
from planner.context import PlanningContext
from planner.errors import NoFeasiblePathError, PlannerError
from planner.optimise import adam_optimise
from planner.pattern_belief import plan_belief_track
from planner.pattern_lanes import default_lane_direction_deg
from planner.patterns import PatternVariant, plan_variant
from planner.pipeline import check_paths, finish, make_objective, seed_for_altitude
from planner.plan import PlanResult
from planner.pos import Particles, found_share, hedge_tracks, make_particles, plan_pos, team_hazard
from planner.searcher import SearcherTrack, tracks_from
from planner.searcher_progress import continue_searchers
from planner.sortie import fit_sorties

logger = logging.getLogger(__name__)
Tensor = torch.Tensor
FloatArray = NDArray[np.float64]
StopFn = Callable[[], bool]
StageProgress = Callable[[str, float], None]
SEED_PATTERNS = (("parallel_track", "lkp"), ("parallel_track", "centroid"), ("expanding_square", "lkp"))


def pos_particles(ctx: PlanningContext, rng: np.random.Generator) -> Particles:
    """The objective's particles for ``ctx``: walkers over the UAVs' flight window, hedged like the risk
    planner's heatmap (``isotropic_weight`` of them turned about the LKP at random).

    With ``world.observed`` the window starts at its ``at_s``: the hedged walkers are reweighted by what was
    searched and the clues (:func:`planner.belief_update.observed_belief`), and the anticipated searchers
    count only from ``at_s`` on (:func:`remaining_searchers`). The particles are a uniform subset
    carrying their belief weights, so only that subset is reweighted (the same weights, renormalised, as
    reweighting every walker: 1,500 of ``wide``'s 25,000 walkers, not all of them)."""
    s = ctx.world.scenario
    flight_s = max((u.path_length_budget_m / u.speed_m_s for u in s.uav_team.uavs), default=0.0)
    p = ctx.params.pos
    observed, start_s, every = ctx.world.observed, s.timing.search_start_s, ctx.world.walkers
    if observed is None:
        walkers = hedge_tracks(every, s.lkp_enu_m, ctx.params.isotropic_weight, rng)
        return make_particles(walkers, start_s, flight_s, p.n_particles, ctx.world.searcher_tracks, p.detection, rng)
    some = every.subset(np.sort(rng.choice(every.n_walkers, min(p.n_particles, every.n_walkers), replace=False)))
    walkers = hedge_tracks(some, s.lkp_enu_m, ctx.params.isotropic_weight, rng)
    belief = observed_belief(walkers, observed, start_s)
    searchers = remaining_searchers(ctx, observed.at_s - start_s)
    return make_particles(
        walkers, observed.at_s, flight_s, p.n_particles, searchers, p.detection, rng, weights=belief.weights
    )


def remaining_searchers(ctx: PlanningContext, at_s: float) -> tuple[SearcherTrack, ...]:
    """The anticipated searchers' coverage from ``at_s`` (since the search start) on, times since then: continued
    from the teams' ground tracks (``follow_teams``) or by their schedule."""
    observed = ctx.world.observed
    if not ctx.params.pos.follow_teams or observed is None:
        return tracks_from(ctx.world.searcher_tracks, at_s)
    walked = [t for searched in observed.searched for t in searched.searcher]
    return continue_searchers(ctx.world.searcher_tracks, walked, at_s)


class TeamPos:
    """POS of a team's control polygons on fixed particles (sample counts fixed per plan)."""

    def __init__(self, ctx: PlanningContext, particles: Particles) -> None:
        self.ctx = ctx
        self.particles = particles
        self.speeds_m_s = [u.speed_m_s for u in ctx.world.scenario.uav_team.uavs]

    def counts(self, control_points: list[FloatArray]) -> list[Tensor]:
        spacing = self.ctx.params.pos.sample_spacing_m
        return [chain_ops.sample_plan(cp, spacing, max_per_segment=64) for cp in control_points]

    def value(self, control_points: list[Tensor], counts: list[Tensor]) -> Tensor:
        return plan_pos(control_points, counts, self.speeds_m_s, self.particles, self.ctx.params.pos.detection)

    def of(self, control_points: list[FloatArray]) -> float:
        return float(self.per_particle(control_points).sum())

    def per_particle(self, control_points: list[FloatArray]) -> FloatArray:
        """``(n,)`` each particle's share of POS, ``w_i (1 - exp(-Lambda_i))``: they sum to :meth:`of`."""
        cps, p = [torch.tensor(cp) for cp in control_points], self.particles
        with torch.no_grad():
            hazard = team_hazard(cps, self.counts(control_points), self.speeds_m_s, p, self.ctx.params.pos.detection)
            return found_share(hazard, p).numpy()


def belief_track_seeds(
    ctx: PlanningContext, particles: Particles, alt_agl_m: float, rng: np.random.Generator
) -> list[tuple[str, Callable[[], list[FloatArray]]]]:
    """Jobs building the belief-shaped parallel tracks (:mod:`planner.pattern_belief`) at ``alt_agl_m``, lanes
    along the area's longer side and across it."""
    along = default_lane_direction_deg(ctx)
    jobs = []
    for d in (along, along + 90.0):

        def track(c: PlanningContext, d: float = d) -> PlanResult:
            return plan_belief_track(c, particles, alt_agl_m, rng, d)

        jobs.append((f"belief_track/{d % 180:g}deg@{alt_agl_m:g}m", _sortie_seed(ctx, track)))
    return jobs


def candidate_seeds(
    ctx: PlanningContext,
    rng: np.random.Generator,
    progress: StageProgress | None = None,
    particles: Particles | None = None,
    belief_only: bool = False,
) -> list[tuple[str, list[FloatArray]]]:
    """Labelled feasible seeds: the belief-shaped tracks on ``particles`` (when given), the patterns and the
    orienteering routes at every seed altitude, the altitudes of highest effort rate first
    (:meth:`planner.params.DetectionModel.effort_rate`), until ``pos.seed_time_budget_s`` has passed (at least
    one). ``belief_only``: the belief-shaped tracks only, possibly none (a replan that has the previous plan)."""
    p = ctx.params.pos
    altitudes = sorted(p.seed_altitudes_m, key=lambda h: -p.detection.effort_rate(h))
    jobs: list[tuple[str, Callable[[], list[FloatArray]]]] = []
    fixed_wing = _fixed_wing(ctx)
    if particles is not None and not fixed_wing:  # the strongest seeds (docs/planner.md 6), so built first
        for alt in altitudes:
            jobs.extend(belief_track_seeds(ctx, particles, alt, rng))
    for alt in altitudes if not belief_only else ():
        for name, datum in SEED_PATTERNS:
            if fixed_wing and name != "parallel_track":
                continue  # only the parallel track flies a turn radius (lanes joined by Dubins turns)
            jobs.append((f"{name}/{datum}@{alt:g}m", _pattern_seed(ctx, PatternVariant(name, alt, datum), rng)))
        if not fixed_wing:
            jobs.append((f"orienteering@{alt:g}m", _orienteering_seed(ctx, alt, rng)))
    out: list[tuple[str, list[FloatArray]]] = []
    started = time.perf_counter()
    for k, (label, make) in enumerate(jobs):
        if out and time.perf_counter() - started > p.seed_time_budget_s:
            logger.info("pos seeding: time budget spent after %d of %d seeds", k, len(jobs))
            break
        if progress:
            progress("seeding from patterns and routes", k / len(jobs))
        try:
            out.append((label, make()))
        except PlannerError as err:  # a pattern that cannot be flown here is simply not a seed
            logger.debug("seed %s skipped: %s", label, err)
    if not out and not belief_only:
        raise NoFeasiblePathError("no pattern or orienteering seed could be flown within the budgets")
    return out


def warm_seeds(ctx: PlanningContext, control_points: list[FloatArray] | None) -> list[tuple[str, list[FloatArray]]]:
    """``[("previous plan", control_points)]`` when they are one path per UAV, from its start to its end, and
    pass every exact check (rules, budgets, air time) in ``ctx``; else ``[]``."""
    if control_points is None or not flyable_here(ctx, control_points):
        return []
    return [("previous plan", [cp.copy() for cp in control_points])]


def flyable_here(ctx: PlanningContext, control_points: list[FloatArray]) -> bool:
    """Whether ``control_points`` are one path per UAV, from its start to its end, passing every exact check
    (rules, budgets, air time) in ``ctx``."""
    uavs = ctx.world.scenario.uav_team.uavs
    if len(control_points) != len(uavs):
        return False
    for cp, u in zip(control_points, uavs, strict=True):
        if np.linalg.norm(cp[0, :2] - u.start_enu_m) > 1e-6 or np.linalg.norm(cp[-1, :2] - u.end_enu_m) > 1e-6:
            return False
    return all(c.ok for c in check_paths(ctx, control_points))


def _fixed_wing(ctx: PlanningContext) -> bool:
    return any(u.limits.min_turn_radius_m > 0 for u in ctx.world.scenario.uav_team.uavs)


def _orienteering_seed(
    ctx: PlanningContext, alt_agl_m: float, rng: np.random.Generator
) -> Callable[[], list[FloatArray]]:
    return lambda: seed_for_altitude(ctx, alt_agl_m, rng)


def _pattern_seed(
    ctx: PlanningContext, variant: PatternVariant, rng: np.random.Generator
) -> Callable[[], list[FloatArray]]:
    return _sortie_seed(ctx, lambda c: plan_variant(c, variant, rng))


def _sortie_seed(ctx: PlanningContext, plan: Callable[[PlanningContext], PlanResult]) -> Callable[[], list[FloatArray]]:
    """A seed job: ``plan`` flown with sorties that fit their air time (:func:`planner.sortie.fit_sorties`)."""
    return lambda: [p.control_points_m.copy() for p in fit_sorties(ctx, plan).uav_paths]


def plan_pos_search(
    ctx: PlanningContext,
    rng: np.random.Generator,
    should_stop: StopFn | None = None,
    progress: StageProgress | None = None,
    particles: Particles | None = None,
    warm_start: list[FloatArray] | None = None,
    extra_seeds: list[tuple[str, list[FloatArray]]] | None = None,
) -> PlanResult:
    """Seed, optimise, and return the plan with the higher POS of the best seed and the optimised one
    (on ``particles`` when given, else :func:`pos_particles`). ``warm_start``: an earlier plan's control
    polygons; while they still pass every exact check here they are a seed beside the belief-shaped tracks on
    the current particles only (a replan: the previous plan, and lanes over where the belief now is), else the
    usual seeds are built. ``extra_seeds``: labelled plans scored beside the built seeds (those failing a check
    here are dropped)."""
    t0 = time.perf_counter()
    team = TeamPos(ctx, particles if particles is not None else pos_particles(ctx, rng))
    warm = warm_seeds(ctx, warm_start)
    seeds = warm + candidate_seeds(ctx, rng, progress, team.particles, belief_only=bool(warm))
    seeds += [(label, cps) for label, cps in extra_seeds or [] if flyable_here(ctx, cps)]
    scored = [(team.of(cps), label, cps) for label, cps in seeds]
    seed_pos, label, seed = max(scored, key=lambda s: s[0])
    logger.info("pos seed %s: POS %.4f (of %d seeds)", label, seed_pos, len(scored))
    if _fixed_wing(ctx):  # Adam's C1 chains would bend a fixed-wing seed's Dubins turns: keep the seed
        return finish(ctx, "pos", seed, t0, False, 0)
    counts = team.counts(seed)
    objective = make_objective(ctx, seed, counts, value=lambda cps: 1.0 - team.value(cps, counts))
    r, uavs = ctx.rules, ctx.world.scenario.uav_team.uavs
    chains = [Chain(u.start_enu_m, u.end_enu_m, r.alt_min_agl_m, r.alt_max_agl_m) for u in uavs]
    result = adam_optimise(
        chains,
        seed,
        objective,
        lambda cps: all(c.ok for c in check_paths(ctx, cps)),
        ctx.params.adam,
        should_stop,
        (lambda f: progress("optimising POS", f)) if progress else None,
    )
    final = result.control_points
    final_pos = team.of(final)
    if final_pos <= seed_pos or not _holds_out(ctx, seed, final, rng):
        final, final_pos = seed, seed_pos
    logger.info("pos plan: POS %.4f (seed %.4f, %d iterations)", final_pos, seed_pos, result.iterations)
    return finish(ctx, "pos", final, t0, result.stopped_early, result.iterations)


def _holds_out(
    ctx: PlanningContext, seed: list[FloatArray], optimised: list[FloatArray], rng: np.random.Generator
) -> bool:
    """Whether ``optimised`` also beats ``seed`` on a second draw of particles from the same belief, by more than
    twice the paired standard error of the difference (always, with ``pos.holdout`` off). Adam fits the
    particles it is given: on ``wide`` an optimised plan 7 % better than its seed on its own 1,500 particles was
    1 % worse on a fresh draw, and found fewer people."""
    if not ctx.params.pos.holdout:
        return True
    check = TeamPos(ctx, pos_particles(ctx, rng))
    d = check.per_particle(optimised) - check.per_particle(seed)
    gain, se = float(d.sum()), float(np.sqrt(len(d)) * d.std(ddof=1)) if len(d) > 1 else 0.0
    logger.info("pos hold-out: optimised beats its seed by %.4f (se %.4f) on a fresh draw", gain, se)
    return gain > 2.0 * se
