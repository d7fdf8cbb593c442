"""The belief after what happened: "searched, not found" and clues reweight the lost-person particles."""

from __future__ import annotations

import numpy as np
import pytest

from planner.belief_update import (
    Clue,
    Searched,
    belief_grid,
    particle_positions,
    poa_per_region,
    searched_hazard,
    update_belief,
)
from planner.evaluate import DetectionParams, judge
from planner.evaluate_passes import moving_population, searcher_passes, uav_passes
from planner.grid import GridSpec
from planner.lost_person import WalkerTracks
from planner.plan import TimedTrack

DET = DetectionParams(time_step_s=2.0)
START_S = 600.0


def _walkers(rng: np.random.Generator, n: int = 2000, moving: bool = True) -> WalkerTracks:
    """People spread over a 1 km square, drifting east at up to 0.5 m/s, snapshots a minute apart."""
    times = np.arange(0.0, 3600.0 + 1, 60.0)
    start = rng.uniform(0, 1000, (n, 2))
    drift = np.column_stack([rng.uniform(0, 0.5 if moving else 0.0, n), np.zeros(n)])
    pos = start[None] + times[:, None, None] * drift[None]
    return WalkerTracks(times, pos.astype(np.float32), "test")


def _uav_lane(y_m: float, alt_m: float = 40.0, t0_s: float = 0.0) -> TimedTrack:
    x = np.linspace(0.0, 1000.0, 201)
    t = t0_s + x / 10.0
    return TimedTrack(t, np.column_stack([x, np.full_like(x, y_m)]), np.full_like(x, alt_m))


def _searcher(x_m: float) -> TimedTrack:
    y = np.linspace(0.0, 1000.0, 401)
    return TimedTrack(y / 1.0, np.column_stack([np.full_like(y, x_m), y]), np.zeros_like(y))


def test_pos_so_far_is_what_the_evaluator_says_these_tracks_found() -> None:
    walkers = _walkers(np.random.default_rng(0))
    searched = Searched((_uav_lane(300.0), _uav_lane(700.0, 60.0)), (_searcher(500.0),), DET, 1200.0)
    belief = update_belief(walkers, searched, START_S, (), 1e6)
    times = np.arange(0.0, 1200.0 + 1e-9, DET.time_step_s)
    pop = moving_population(walkers, START_S, times)
    uav = uav_passes(list(searched.uav), pop, DET.camera_fov_deg)
    found = judge(DET, times, pop, [uav], searcher_passes(list(searched.searcher), pop, DET.searcher_radius_m))
    assert belief.pos_so_far == pytest.approx(float(found.found_fraction[-1]), abs=1e-9)
    assert 0.05 < belief.pos_so_far < 0.9


def test_a_pass_over_a_particle_lowers_its_weight_by_the_miss_probability() -> None:
    walkers = _walkers(np.random.default_rng(1), moving=False)
    searched = Searched((_uav_lane(500.0, alt_m=40.0),), (), DET, 200.0)
    hazard = searched_hazard(walkers, searched, START_S)
    y = walkers.positions_enu_m[0, :, 1]
    half_swath = 40.0 * np.tan(np.radians(DET.camera_fov_deg) / 2)
    under, far = np.abs(y - 500.0) < 0.8 * half_swath, np.abs(y - 500.0) > 1.2 * half_swath
    p = float(DET.uav_detection_probability(np.array([40.0]))[0])
    assert np.allclose(hazard[under], -np.log(1.0 - p)) and np.all(hazard[far] == 0.0)
    belief = update_belief(walkers, searched, START_S, (), 1e6)
    ratio = belief.weights[under].mean() / belief.weights[far].mean()
    assert ratio == pytest.approx(1.0 - p, rel=1e-9)


def test_nothing_searched_yet_leaves_the_prior() -> None:
    walkers = _walkers(np.random.default_rng(2))
    belief = update_belief(walkers, Searched((), (), DET, 0.0), START_S, (), 1e6)
    assert belief.pos_so_far == 0.0 and np.allclose(belief.weights, 1.0 / walkers.n_walkers)


def test_a_clue_pulls_the_belief_to_it_as_far_as_it_is_trusted() -> None:
    walkers = _walkers(np.random.default_rng(3))
    nothing = Searched((), (), DET, 0.0)
    at = np.array([800.0, 200.0])
    t_s = START_S + 900.0
    xy = walkers.positions_at(t_s).astype(np.float64)
    prior_d = np.linalg.norm(xy - at, axis=1).mean()

    def mean_distance(confidence: float) -> float:
        b = update_belief(walkers, nothing, START_S, (Clue(at, t_s, confidence, 80.0),), 1e6)
        return float(b.weights @ np.linalg.norm(xy - at, axis=1))

    assert mean_distance(0.0) == pytest.approx(prior_d)
    assert mean_distance(1.0) < mean_distance(0.5) < mean_distance(0.1) < prior_d
    assert mean_distance(1.0) < 150.0


def test_the_belief_grid_holds_all_the_mass_inside_or_outside() -> None:
    walkers = _walkers(np.random.default_rng(4))
    belief = update_belief(walkers, Searched((_uav_lane(400.0),), (), DET, 300.0), START_S, (), 1e6)
    grid = GridSpec.from_extent(1000.0, 1000.0, 50.0)
    cells, outside = belief_grid(belief, grid, START_S + 3000.0)  # by then the drift took some out east
    assert cells.shape == grid.shape and outside > 0.0
    assert cells.sum() + outside == pytest.approx(1.0)


def test_poa_per_sector_splits_the_mass_where_the_particles_are() -> None:
    walkers = _walkers(np.random.default_rng(5), moving=False)
    belief = update_belief(walkers, Searched((_uav_lane(250.0),), (), DET, 200.0), START_S, (), 1e6)
    xy = particle_positions(belief, START_S)
    west, east = xy[:, 0] < 500.0, xy[:, 0] >= 500.0
    south = xy[:, 1] < 500.0
    poa = poa_per_region(belief, {"west": west, "east": east, "south": south})
    assert poa["west"] + poa["east"] == pytest.approx(1.0)
    # the UAV's lane at y = 250 m searched part of the south half and found no one: it holds less than before
    assert poa["south"] < south.mean() - 0.005


def test_reweighting_a_subset_gives_the_subsets_share_of_the_whole_belief() -> None:
    """Why the POS planner reweights only its particles: a particle's weight depends on its own track, so the
    belief of a subset is the whole belief restricted to it and renormalised."""
    walkers = _walkers(np.random.default_rng(4))
    searched = Searched((_uav_lane(300.0),), (_searcher(500.0),), DET, 1200.0)
    clue = Clue(np.array([600.0, 450.0]), START_S + 900.0, 0.8, 80.0)
    whole = update_belief(walkers, searched, START_S, (clue,), 1e6)
    pick = np.sort(np.random.default_rng(5).choice(walkers.n_walkers, 300, replace=False))
    part = update_belief(walkers.subset(pick), searched, START_S, (clue,), 1e6)
    assert np.allclose(part.weights, whole.weights[pick] / whole.weights[pick].sum(), rtol=1e-9, atol=1e-15)
    assert part.weights.std() > 0.5 * part.weights.mean()  # the track and the clue did move the weights
