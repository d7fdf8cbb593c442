"""The POS objective: one pass detects with p(h) inside the swath, passes saturate, the searchers count,
moving people are seen where they are when the UAV passes, and the gradient points toward the people."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from planner import chain as chain_ops
from planner.lost_person import WalkerTracks
from planner.params import DetectionModel
from planner.pos import Particles, SnapshotIndex, make_particles, plan_pos, pos, searcher_hazard, uav_hazard
from planner.scenario import NoFlyZone
from planner.searcher import SearcherTrack

DET = DetectionModel()


def straight(y_m: float, alt_agl_m: float, x0_m: float = 0.0, x1_m: float = 400.0, n_seg: int = 5) -> torch.Tensor:
    xs = np.linspace(x0_m, x1_m, 3 * n_seg + 1)
    cp = np.column_stack([xs, np.full_like(xs, y_m), np.full_like(xs, alt_agl_m)])
    return torch.tensor(cp, requires_grad=True)


def still(points_enu_m: np.ndarray, hazard: np.ndarray | None = None) -> Particles:
    n = len(points_enu_m)
    return Particles(
        np.array([0.0]),
        torch.tensor(np.asarray(points_enu_m, dtype=np.float64)[None]),
        torch.full((n,), 1.0 / n, dtype=torch.float64),
        torch.tensor(np.zeros(n) if hazard is None else hazard),
    )


def detected(cp: torch.Tensor, particles: Particles, speed_m_s: float = 8.0) -> np.ndarray:
    counts = chain_ops.sample_plan(cp.detach().numpy(), 5.0, 64)
    return (1.0 - torch.exp(-uav_hazard(cp, counts, speed_m_s, particles, DET))).detach().numpy()


@pytest.mark.parametrize("alt_agl_m", [30.0, 60.0, 100.0])
def test_one_pass_detects_with_the_pass_probability_inside_the_swath_only(alt_agl_m: float) -> None:
    half = alt_agl_m * DET.half_tan
    people = np.array([[200.0, 0.0], [200.0, 0.5 * half], [200.0, -0.5 * half], [200.0, 1.6 * half]])
    p = detected(straight(0.0, alt_agl_m), still(people))
    assert p[:3] == pytest.approx(np.full(3, DET.pass_probability(alt_agl_m)), rel=0.03)
    assert p[3] < 0.01


def test_passes_saturate_as_independent_looks() -> None:
    people = np.array([[200.0, 0.0]])
    one = straight(0.0, 60.0)
    back_and_forth = torch.cat([one[:-1], torch.flip(one, [0])]).detach().requires_grad_(True)
    p1 = float(detected(one, still(people))[0])
    p2 = float(detected(back_and_forth, still(people))[0])
    assert p2 == pytest.approx(1.0 - (1.0 - p1) ** 2, rel=0.02)


def test_the_searchers_hazard_counts_and_the_uav_gets_only_what_is_left() -> None:
    people = np.array([[200.0, 0.0], [200.0, 500.0]])
    cp = straight(0.0, 60.0)
    counts = chain_ops.sample_plan(cp.detach().numpy(), 5.0, 64)
    alone = plan_pos([cp], [counts], [8.0], still(people), DET)
    with_searchers = plan_pos([cp], [counts], [8.0], still(people, np.array([2.0, 2.0])), DET)
    p_uav = DET.pass_probability(60.0)
    p_s = 1.0 - np.exp(-2.0)
    assert float(alone.detach()) == pytest.approx(0.5 * p_uav, rel=0.02)
    expected = 0.5 * (1.0 - (1.0 - p_uav) * (1.0 - p_s)) + 0.5 * p_s
    assert float(with_searchers.detach()) == pytest.approx(expected, rel=0.02)


def test_a_moving_person_is_seen_where_they_are_when_the_uav_passes() -> None:
    # The person stands at x = 300 m until t = 20 s, then is 200 m north: a UAV at 8 m/s reaches x = 300 m at
    # t = 37.5 s and misses them; one flying the same line at y = 200 m sees them.
    times = np.array([0.0, 20.0, 21.0, 600.0])
    track = np.array([[300.0, 0.0], [300.0, 0.0], [300.0, 200.0], [300.0, 200.0]])
    particles = Particles(
        times, torch.tensor(track[:, None, :]), torch.ones(1, dtype=torch.float64), torch.zeros(1, dtype=torch.float64)
    )
    assert detected(straight(0.0, 60.0), particles)[0] < 0.01
    assert detected(straight(200.0, 60.0), particles)[0] == pytest.approx(DET.pass_probability(60.0), rel=0.02)


def test_the_gradient_moves_the_path_toward_unseen_people() -> None:
    half = 60.0 * DET.half_tan
    people = np.array([[200.0, 1.2 * half], [220.0, 1.3 * half]])
    cp = straight(0.0, 60.0)
    counts = chain_ops.sample_plan(cp.detach().numpy(), 5.0, 64)
    value = plan_pos([cp], [counts], [8.0], still(people), DET)
    value.backward()
    assert cp.grad is not None
    step = cp.detach().clone()
    step[1:-1, 1] += 5.0 * torch.sign(cp.grad[1:-1, 1])  # ascend in y, end points fixed
    assert float(cp.grad[:, 1].sum()) > 0
    assert float(plan_pos([step], [counts], [8.0], still(people), DET)) > float(value.detach())


def test_sweep_width_peaks_where_the_formula_says() -> None:
    h = np.linspace(10.0, 200.0, 2000)
    best = h[int(np.argmax(DET.sweep_width_m(h)))]
    assert best == pytest.approx(DET.uav_half_alt_m / np.sqrt(2.0 * np.log(2.0)), abs=0.2)


def test_particles_carry_the_searchers_hazard_on_their_own_tracks() -> None:
    # Two walkers: one on the searcher's line, one 100 m away; the searcher walks past both once.
    times = np.array([0.0, 100.0, 10000.0])
    positions = np.array([[[50.0, 0.0], [50.0, 100.0]]] * 3, dtype=np.float32)
    walkers = WalkerTracks(times, positions, "test")
    searcher = SearcherTrack(
        "s1", "A", np.array([0.0, 200.0]), np.array([[0.0, 0.0], [200.0, 0.0]]), np.zeros((0, 2)), True
    )
    det = DetectionModel(searcher_radius_m=10.0, searcher_p=0.5)
    particles = make_particles(walkers, 100.0, 1000.0, 2, (searcher,), det, np.random.default_rng(0))
    hazard = particles.searcher_hazard.numpy()
    assert hazard[0] == pytest.approx(-np.log(0.5), rel=0.05) and hazard[1] == 0.0
    assert float(pos(torch.zeros(2, dtype=torch.float64), particles)) == pytest.approx(0.25, rel=0.05)


def _dense_searcher_hazard(
    walkers: WalkerTracks, start_s: float, tracks: tuple[SearcherTrack, ...], det: DetectionModel
) -> np.ndarray:
    """Every walker measured at every 5 m step of every track (the definition the indexed sum must match)."""
    hazard = np.zeros(walkers.n_walkers)
    for track in tracks:
        s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(track.positions_enu_m, axis=0), axis=1))]
        grid = np.linspace(0.0, s[-1], int(np.ceil(s[-1] / 5.0)) + 1)
        xy = np.column_stack([np.interp(grid, s, track.positions_enu_m[:, k]) for k in (0, 1)])
        t = np.interp(grid, s, track.times_s)
        for a, b, ta, tb in zip(xy[:-1], xy[1:], t[:-1], t[1:], strict=True):
            people = walkers.positions_at(start_s + 0.5 * (ta + tb))
            inside = np.linalg.norm(people - 0.5 * (a + b), axis=1) <= det.searcher_radius_m
            hazard += inside * -np.log1p(-det.searcher_p) * np.linalg.norm(b - a) / (2.0 * det.searcher_radius_m)
    return hazard


def test_the_searchers_hazard_is_the_sum_over_every_step_and_walker() -> None:
    # walkers that move fast between snapshots (the index must widen its search by their reach), searchers
    # that walk through them, before the first snapshot and past the last one
    rng = np.random.default_rng(3)
    times = np.array([0.0, 60.0, 120.0, 180.0])
    positions = np.cumsum(rng.normal(0.0, 25.0, (4, 400, 2)), axis=0).astype(np.float32) + 100.0
    walkers = WalkerTracks(times, positions, "test")
    tracks = tuple(
        SearcherTrack(f"s{k}", "A", np.array([0.0, 150.0, 400.0]), rng.uniform(0.0, 200.0, (3, 2)), np.zeros((0, 2)),
                      True)  # fmt: skip
        for k in range(3)
    )
    det = DetectionModel(searcher_radius_m=15.0, searcher_p=0.6)
    start_s = 20.0
    hazard = searcher_hazard(walkers, np.arange(400), start_s, tracks, det)
    reference = _dense_searcher_hazard(walkers, start_s, tracks, det)
    assert np.count_nonzero(reference) > 40  # enough walkers were passed to make the comparison mean something
    assert hazard == pytest.approx(reference, abs=1e-9)
    picked = np.array([3, 50, 399])
    assert searcher_hazard(walkers, picked, start_s, tracks, det) == pytest.approx(reference[picked], abs=1e-9)


@pytest.mark.parametrize("n_times", [1, 5])
def test_the_snapshot_index_finds_exactly_the_walkers_within_each_radius(n_times: int) -> None:
    # a dense cluster and a few far strays (cells sized for the radii, not the spread), walkers that move fast
    # between snapshots, points inside, beside and far outside the walkers, times before, between and after
    rng = np.random.default_rng(11)
    times = 60.0 * np.arange(n_times)
    start = np.vstack([rng.normal(0.0, 30.0, (900, 2)), rng.uniform(-3000.0, 3000.0, (20, 2))])
    steps = rng.normal(0.0, 20.0, (n_times, len(start), 2))
    positions = (start + np.cumsum(steps, axis=0)).astype(np.float32)
    index = SnapshotIndex(times, positions)
    walkers = WalkerTracks(times, positions, "test")
    xy = np.vstack([rng.normal(0.0, 60.0, (300, 2)), rng.uniform(-4000.0, 4000.0, (60, 2))])
    t = rng.uniform(-30.0, 60.0 * n_times + 30.0, len(xy))
    radius = rng.uniform(2.0, 120.0, len(xy))
    for r in (radius, radius[::-1].copy()):  # the second call reuses the grids the first one sized
        m, i = index.near(xy, t, r)
        where = np.stack([walkers.positions_at(float(tm)) for tm in t])  # every walker at every query's time
        d = np.linalg.norm(where - xy[:, None], axis=2)
        expected = set(zip(*np.nonzero(d <= r[:, None]), strict=True))
        assert len(expected) > 5000  # many pairs, inside the cluster and not
        assert len(m) == len(set(zip(m.tolist(), i.tolist(), strict=True))) == len(expected)  # no pair twice
        assert set(zip(m.tolist(), i.tolist(), strict=True)) == expected


def test_the_pos_planner_is_safe_and_never_below_its_best_seed_by_its_own_objective() -> None:
    from dataclasses import replace

    from planner.context import make_context
    from planner.params import PosParams
    from planner.patterns import plan_pattern
    from planner.pos_planner import TeamPos, candidate_seeds, plan_pos_search, pos_particles
    from tests.planner.test_planner import FAST, _independent_check, small_world

    world = small_world(4, zones=(NoFlyZone("z", np.array([150.0, 80.0]), 20.0),))
    params = replace(FAST, pos=PosParams(n_particles=800, seed_altitudes_m=(40.0, 70.0)))
    ctx = make_context(world, params)
    plan = plan_pos_search(ctx, np.random.default_rng(1))
    assert plan.method == "pos" and all(c.ok for c in plan.checks)
    for path, uav in zip(plan.uav_paths, world.scenario.uav_team.uavs, strict=True):
        _independent_check(world, path.control_points_m, uav)
    team = TeamPos(ctx, pos_particles(ctx, np.random.default_rng(1)))  # the same particles: same rng draws
    final = team.of([p.control_points_m for p in plan.uav_paths])
    seeds = [team.of(cps) for _, cps in candidate_seeds(ctx, np.random.default_rng(2))]
    lawnmower = plan_pattern(ctx, "lawnmower", 60.0, np.random.default_rng(3))
    assert final >= max(seeds) - 0.01  # seeds drawn again with other RRT detours differ a little
    assert final > team.of([p.control_points_m for p in lawnmower.uav_paths])


def test_hedging_turns_a_share_of_the_walkers_about_the_lkp_keeping_their_distances() -> None:
    from planner.pos import hedge_tracks

    rng = np.random.default_rng(0)
    lkp = np.array([100.0, 200.0])
    east = np.zeros((3, 4000, 2), dtype=np.float32)
    east[:, :, 0] = lkp[0] + np.array([0.0, 50.0, 120.0], dtype=np.float32)[:, None]  # all walk due east
    east[:, :, 1] = lkp[1]
    walkers = WalkerTracks(np.array([0.0, 60.0, 120.0]), east, "test")
    hedged = hedge_tracks(walkers, lkp, 0.5, rng)
    d0 = np.linalg.norm(east - lkp.astype(np.float32), axis=2)
    d1 = np.linalg.norm(hedged.positions_enu_m - lkp.astype(np.float32), axis=2)
    assert np.allclose(d0, d1, atol=1e-3)
    moved = np.abs(hedged.positions_enu_m[-1, :, 1] - lkp[1]) > 1.0
    assert 0.45 < moved.mean() < 0.55
    assert hedge_tracks(walkers, lkp, 0.0, rng) is walkers
