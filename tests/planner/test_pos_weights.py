"""Weighted POS particles: equal weights are the prior exactly, a belief's weights are kept in proportion, the
plan spends less flight where the particles weigh nothing, and an observed incident plans on its belief."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from planner.belief_update import Clue, Observed, Searched, observed_belief
from planner.context import make_context
from planner.evaluate import DetectionParams
from planner.lost_person import WalkerTracks
from planner.params import AdamParams, DetectionModel, PosParams
from planner.plan import PlanResult, TimedTrack
from planner.pos import Particles, make_particles
from planner.pos_planner import TeamPos, plan_pos_search, pos_particles, remaining_searchers, warm_seeds
from planner.searcher import SearcherTrack, tracks_from
from tests.planner.test_planner import FAST, small_world

PARAMS = replace(FAST, pos=PosParams(n_particles=800, seed_altitudes_m=(40.0,)))
# ended by the iteration count, never the clock: the same plans on a loaded machine
STEADY = replace(PARAMS, adam=AdamParams(max_iterations=60, time_budget_s=60.0))
LKP_M, CORE_M = np.array([150.0, 150.0]), 60.0  # small_world's LKP, and the disc about it the test empties


def _walkers(n: int = 500) -> WalkerTracks:
    rng = np.random.default_rng(0)
    start = rng.uniform(0.0, 300.0, (n, 2))
    times = np.arange(0.0, 1800.0 + 1, 60.0)
    return WalkerTracks(times, np.repeat(start[None], len(times), axis=0).astype(np.float32), "test")


def test_equal_weights_are_the_prior_exactly_and_a_belief_keeps_its_proportions() -> None:
    walkers = _walkers()
    n = walkers.n_walkers
    plain = make_particles(walkers, 600.0, 600.0, 200, (), DetectionModel(), np.random.default_rng(3))
    equal = make_particles(
        walkers, 600.0, 600.0, 200, (), DetectionModel(), np.random.default_rng(3), weights=np.full(n, 1.0 / n)
    )
    assert torch.equal(plain.weight, equal.weight) and torch.equal(plain.positions_enu_m, equal.positions_enu_m)
    w = np.where(walkers.positions_enu_m[0, :, 0] < 150.0, 3.0, 1.0)
    skewed = make_particles(walkers, 600.0, 600.0, 200, (), DetectionModel(), np.random.default_rng(3), weights=w)
    west = skewed.positions_enu_m[0, :, 0].numpy() < 150.0
    sw = skewed.weight.numpy()
    assert sw.sum() == pytest.approx(1.0) and np.allclose(sw[west] / sw[~west].max(), 3.0)


def _flown_in_core_m(plan: PlanResult) -> float:
    total = 0.0
    for path in plan.uav_paths:
        pts = path.sample(2.0)[:, :2]
        mid, ds = 0.5 * (pts[1:] + pts[:-1]), np.linalg.norm(np.diff(pts, axis=0), axis=1)
        total += float(ds[np.linalg.norm(mid - LKP_M, axis=1) < CORE_M].sum())
    return total


def test_the_plan_spends_less_flight_where_the_particles_weigh_nothing() -> None:
    ctx = make_context(small_world(4), STEADY)
    prior = pos_particles(ctx, np.random.default_rng(1))
    core = np.linalg.norm(prior.positions_enu_m[0].numpy() - LKP_M, axis=1) < CORE_M
    assert 0.3 < core.mean() < 0.8  # the disc held much of the prior
    w = np.where(core, 0.0, prior.weight.numpy())  # nobody left in the disc
    emptied = Particles(prior.times_s, prior.positions_enu_m, torch.tensor(w / w.sum()), prior.searcher_hazard)
    base = plan_pos_search(ctx, np.random.default_rng(2), particles=prior)
    moved = plan_pos_search(ctx, np.random.default_rng(2), particles=emptied)
    assert all(c.ok for c in moved.checks)
    assert _flown_in_core_m(moved) < 0.7 * _flown_in_core_m(base)  # 439 m -> 242 m as measured


def test_an_observed_incident_plans_from_its_time_on_its_belief() -> None:
    world = small_world(4)
    start_s = world.scenario.timing.search_start_s
    clue = Clue(np.array([230.0, 150.0]), start_s + 200.0, 1.0, 20.0)
    observed = Observed(start_s + 300.0, (), (clue,), 300.0 * 300.0)
    ctx = make_context(replace(world, observed=observed), PARAMS)
    particles = pos_particles(ctx, np.random.default_rng(1))
    assert particles.times_s[0] <= 0.0 <= particles.times_s[1]  # the window starts at the plan time
    assert particles.times_s[0] + observed.at_s >= start_s + 300.0 - 60.0
    near = np.linalg.norm(particles.positions_enu_m[0].numpy() - clue.xy_enu_m, axis=1) < 80.0
    assert float(particles.weight[torch.tensor(near)].sum()) > 0.8  # the clue holds the belief
    belief = observed_belief(world.walkers, observed, start_s)
    assert belief.weights.sum() == pytest.approx(1.0)


def test_the_searchers_count_only_from_the_plan_time_on() -> None:
    track = SearcherTrack(
        "s1", "A", np.array([0.0, 100.0, 200.0, 300.0]), np.array([[0.0, 0], [10, 0], [20, 0], [30, 0]]),
        np.zeros((0, 2)), True,
    )  # fmt: skip
    (later,) = tracks_from((track,), 150.0)
    assert np.allclose(later.times_s, [50.0, 150.0]) and np.allclose(later.positions_enu_m[:, 0], [20.0, 30.0])
    assert tracks_from((track,), 0.0) == (track,) and tracks_from((track,), 250.0) == ()


def test_a_replan_starts_from_the_previous_plan_while_it_still_passes_every_check() -> None:
    ctx = make_context(small_world(4), PARAMS)
    first = plan_pos_search(ctx, np.random.default_rng(1))
    previous = [p.control_points_m for p in first.uav_paths]
    ((label, seed),) = warm_seeds(ctx, previous)
    assert label == "previous plan" and all(np.array_equal(a, b) for a, b in zip(seed, previous, strict=True))
    again = plan_pos_search(ctx, np.random.default_rng(1), warm_start=previous)
    team = TeamPos(ctx, pos_particles(ctx, np.random.default_rng(1)))
    assert team.of([p.control_points_m for p in again.uav_paths]) >= team.of(previous) - 1e-12
    shorter = make_context(small_world(4, budget_m=500.0), PARAMS)  # the old paths are now too long
    assert warm_seeds(shorter, previous) == [] and warm_seeds(ctx, previous[:1]) == []


def test_a_replan_from_a_poor_previous_plan_also_flies_lanes_over_the_current_belief() -> None:
    """The previous plan is a seed, not the only one: the belief-shaped tracks on the current particles are
    built beside it (Adam gets a single step here, so what is returned is the better seed)."""
    one_step = replace(PARAMS, adam=AdamParams(max_iterations=1, time_budget_s=60.0))
    ctx = make_context(small_world(4), one_step)
    team = TeamPos(ctx, pos_particles(ctx, np.random.default_rng(1)))
    straight = [
        np.array([[*(u.start_enu_m + (u.end_enu_m - u.start_enu_m) * f), 40.0] for f in (0.0, 1 / 3, 2 / 3, 1.0)])
        for u in ctx.world.scenario.uav_team.uavs
    ]
    assert warm_seeds(ctx, straight)  # a flyable previous plan ...
    again = plan_pos_search(ctx, np.random.default_rng(1), particles=team.particles, warm_start=straight)
    assert all(c.ok for c in again.checks)
    # ... beaten by lanes over the belief (measured: POS 0.547 -> 0.667)
    assert team.of([p.control_points_m for p in again.uav_paths]) > team.of(straight) + 0.05


def test_an_extra_seed_is_scored_beside_the_built_ones_and_dropped_where_it_fails_a_check() -> None:
    from planner.pattern_lanes import plan_parallel_track

    ctx = make_context(small_world(4), PARAMS)
    rng = np.random.default_rng(2)
    team = TeamPos(ctx, pos_particles(ctx, rng))
    box = [p.control_points_m for p in plan_parallel_track(ctx, 40.0, rng, "lkp").uav_paths]
    plan = plan_pos_search(ctx, rng, particles=team.particles, extra_seeds=[("box", box)])
    assert team.of([p.control_points_m for p in plan.uav_paths]) >= team.of(box) - 1e-12
    shorter = make_context(small_world(4, budget_m=500.0), PARAMS)  # the box is too long here: not a seed
    short_plan = plan_pos_search(shorter, rng, extra_seeds=[("box", box)])
    assert all(c.ok for c in short_plan.checks)


def test_a_later_plan_counts_a_late_teams_remaining_coverage_from_where_its_track_puts_it() -> None:
    world = small_world(4)
    start_s = world.scenario.timing.search_start_s
    [route] = world.searcher_tracks
    late_s, at_s = 300.0, 600.0  # the team set off 5 minutes late; the plan is for 10 minutes in
    walked = TimedTrack(route.times_s + late_s, route.positions_enu_m, np.zeros(len(route.times_s))).until(at_s)
    assert walked is not None
    searched = Searched((), (walked,), DetectionParams(), at_s)
    observed = Observed(start_s + at_s, (searched,), (), 300.0 * 300.0)
    follow = make_context(replace(world, observed=observed), PARAMS)
    schedule = make_context(
        replace(world, observed=observed), replace(PARAMS, pos=replace(PARAMS.pos, follow_teams=False))
    )
    [followed] = remaining_searchers(follow, at_s)
    [planned] = remaining_searchers(schedule, at_s)
    [by_schedule] = tracks_from(world.searcher_tracks, at_s)
    np.testing.assert_array_equal(planned.positions_enu_m, by_schedule.positions_enu_m)
    # the team is where the schedule had it 5 minutes ago, and has 5 minutes more of its route ahead
    where = np.array([np.interp(at_s - late_s, route.times_s, route.positions_enu_m[:, k]) for k in (0, 1)])
    assert np.linalg.norm(followed.positions_enu_m[0] - where) < 3.0
    assert followed.times_s[-1] == pytest.approx(planned.times_s[-1] + late_s, abs=4.0)
    # so the particles near the ground the team has yet to walk carry more of its hazard than by the schedule
    on = pos_particles(follow, np.random.default_rng(5)).searcher_hazard.numpy()
    off = pos_particles(schedule, np.random.default_rng(5)).searcher_hazard.numpy()
    assert on.sum() > off.sum()
