"""The search-effectiveness evaluator: detection geometry and probabilities, sweeping, POS."""

from __future__ import annotations

import numpy as np
import pytest

from planner.errors import InvalidScenarioError
from planner.evaluate import DetectionParams, evaluate
from planner.evaluate_passes import (
    Passes,
    expected_found,
    hazard_per_person,
    moving_population,
    searcher_hazard_per_person,
    searcher_passes,
    snapshot_population,
    uav_passes,
)
from planner.grid import GridSpec
from planner.lost_person import Heatmap, WalkerTracks
from planner.plan import TimedTrack

GRID = GridSpec.from_extent(1000.0, 1000.0, 10.0)


def _static_people(points: np.ndarray) -> WalkerTracks:
    pos = np.repeat(points[None].astype(np.float32), 2, axis=0)
    return WalkerTracks(np.array([0.0, 1e5]), pos, "static")


def _uniform_heatmap() -> Heatmap:
    return Heatmap(GRID, np.full(GRID.shape, 1.0 / GRID.n_cells), 0.0, 1)


def _line(alt_agl_m: float, speed_m_s: float, y_m: float = 500.0) -> TimedTrack:
    x = np.array([0.0, 1000.0])
    return TimedTrack(x / speed_m_s, np.column_stack([x, [y_m, y_m]]), np.full(2, alt_agl_m))


def _run(people: np.ndarray, uavs: list[TimedTrack], searchers: list[TimedTrack] = (), seed: int = 0):  # type: ignore[no-untyped-def]
    params = DetectionParams()
    return evaluate(
        uavs, list(searchers), _static_people(people), _uniform_heatmap(), 0.0, 400.0, params,
        np.random.default_rng(seed), n_static=500,
    )  # fmt: skip


@pytest.mark.parametrize("alt", [15.0, 60.0, 100.0])
def test_a_pass_detects_people_in_the_footprint_with_the_altitude_probability(alt: float) -> None:
    rng = np.random.default_rng(1)
    half = alt * np.tan(np.radians(30.0))
    n = 4000
    inside = np.column_stack([rng.uniform(100, 900, n), 500.0 + rng.uniform(-0.9, 0.9, n) * half])
    outside = np.column_stack([rng.uniform(100, 900, n), 500.0 + half + rng.uniform(2.0, 50.0, n)])
    p = float(DetectionParams().uav_detection_probability(np.array([alt]))[0])
    found_in = _run(inside, [_line(alt, 8.0)]).found_pct / 100.0
    assert found_in == pytest.approx(p, abs=4 * np.sqrt(p * (1 - p) / n))
    assert _run(outside, [_line(alt, 8.0)]).found_pct == 0.0


def test_a_fast_uav_does_not_skip_people_between_time_steps() -> None:
    # 40 m/s at 15 m AGL moves 80 m per 2 s step, five times the 17 m footprint width.
    people = np.column_stack([np.linspace(100, 900, 800), np.full(800, 500.0)])
    ev = _run(people, [_line(15.0, 40.0)])
    p = float(DetectionParams().uav_detection_probability(np.array([15.0]))[0])
    assert ev.found_pct / 100.0 == pytest.approx(p, abs=0.05)


def test_searchers_detect_within_their_radius_and_stop_at_their_exit() -> None:
    rng = np.random.default_rng(2)
    near = np.column_stack([rng.uniform(50, 450, 3000), 500.0 + rng.uniform(-9.0, 9.0, 3000)])
    beyond_exit = np.column_stack([rng.uniform(600, 900, 1000), np.full(1000, 500.0)])
    walk = TimedTrack(np.array([0.0, 500.0 / 1.4]), np.array([[0.0, 500.0], [500.0, 500.0]]), np.zeros(2))
    assert _run(near, [], [walk]).found_pct / 100.0 == pytest.approx(0.7, abs=0.04)
    assert _run(beyond_exit, [], [walk]).found_pct == 0.0


def test_found_share_and_pos_grow_with_time_and_pos_is_bounded_by_the_mass_inside() -> None:
    rng = np.random.default_rng(3)
    people = rng.uniform(0, 1000, (2000, 2))
    ev = _run(people, [_line(50.0, 8.0, 300.0), _line(50.0, 8.0, 700.0)])
    assert np.all(np.diff(ev.found_fraction) >= 0) and np.all(np.diff(ev.pos_over_time) >= 0)
    assert 0.0 < ev.found_pct < 100.0
    assert ev.found_by_uav_pct == pytest.approx(ev.found_pct)
    assert 0.0 < ev.pos <= 1.0
    assert 0.0 < ev.mean_time_to_find_s <= 400.0 and ev.expected_time_to_find_s <= 400.0


def test_the_logistic_curve_falls_with_altitude_and_halves_at_its_half_height() -> None:
    p = DetectionParams(uav_curve="logistic", uav_p_max=0.8, uav_half_alt_m=60.0, uav_logistic_width_m=10.0)
    h = np.linspace(0.0, 200.0, 401)
    prob = p.uav_detection_probability(h)
    assert np.all(np.diff(prob) < 0)
    assert float(p.uav_detection_probability(np.array([60.0]))[0]) == pytest.approx(0.4)
    assert float(p.uav_detection_probability(np.array([70.0]))[0]) == pytest.approx(0.8 / (1.0 + np.e))
    assert prob[0] == pytest.approx(0.8, abs=0.002) and prob[0] < 0.8 and prob[-1] < 1e-5


def test_the_gaussian_curve_is_the_calibrated_default() -> None:
    p = DetectionParams()
    assert p.uav_curve == "gaussian"
    assert float(p.uav_detection_probability(np.array([70.0]))[0]) == pytest.approx(0.95 / 2)
    assert np.all(np.diff(p.uav_detection_probability(np.linspace(0.0, 200.0, 201))) < 0)


def test_a_bad_curve_name_or_width_names_its_field() -> None:
    with pytest.raises(InvalidScenarioError) as err:
        DetectionParams(uav_curve="step")
    assert err.value.field == "uav_curve"
    with pytest.raises(InvalidScenarioError) as err:
        DetectionParams(uav_curve="logistic", uav_logistic_width_m=0.0)
    assert err.value.field == "uav_logistic_width_m"


def test_the_evaluator_uses_the_configured_curve() -> None:
    rng = np.random.default_rng(4)
    half = 60.0 * np.tan(np.radians(30.0))
    people = np.column_stack([rng.uniform(100, 900, 2000), 500.0 + rng.uniform(-0.9, 0.9, 2000) * half])
    params = DetectionParams(uav_curve="logistic", uav_p_max=0.8, uav_half_alt_m=60.0)
    ev = evaluate(
        [_line(60.0, 8.0)], [], _static_people(people), _uniform_heatmap(), 0.0, 400.0, params,
        np.random.default_rng(0), n_static=100,
    )  # fmt: skip
    assert ev.found_pct == pytest.approx(40.0, abs=1e-6)  # expectation over detections: exactly p(60 m)


def test_found_shares_are_expectations_so_two_passes_combine_as_independent_looks() -> None:
    # one person, crossed twice by a UAV at 70 m (p = 0.475 each): found with 1 - (1 - p)^2
    x = np.array([0.0, 1000.0, 1000.0, 0.0])
    y = np.array([500.0, 500.0, 560.0, 560.0])
    xy = np.column_stack([x, y])
    steps = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    there_and_back = TimedTrack(np.r_[0.0, np.cumsum(steps)] / 8.0, xy, np.full(4, 70.0))
    person = np.array([[500.0, 530.0]])
    p = 0.95 / 2
    ev = _run(person, [there_and_back])
    assert ev.found_pct / 100.0 == pytest.approx(1.0 - (1.0 - p) ** 2)
    assert ev.found_by_uav_pct == pytest.approx(ev.found_pct)


def test_culled_passes_are_exactly_the_passes_of_a_brute_force_sweep() -> None:
    rng = np.random.default_rng(5)
    n, n_t = 300, 200
    times = np.arange(n_t) * 2.0
    walk = np.cumsum(rng.normal(0.0, 3.0, (n_t, n, 2)), axis=0) + rng.uniform(200, 800, (1, n, 2))
    people = WalkerTracks(times, walk.astype(np.float32), "walk")
    corners = rng.uniform(150, 850, (8, 2))
    legs = np.linalg.norm(np.diff(corners, axis=0), axis=1)
    track = TimedTrack(np.r_[0.0, np.cumsum(legs)] / 6.0, corners, rng.uniform(20.0, 100.0, 8))
    pop = moving_population(people, 0.0, times)
    got = uav_passes([track], pop, 60.0)
    # brute force: every person at every step against the step's swept segment
    xy = np.column_stack([np.interp(times, track.times_s, corners[:, i]) for i in (0, 1)])
    h = np.interp(times, track.times_s, track.alt_agl_m)
    on = (times >= track.times_s[0]) & (times <= track.times_s[-1])
    was = np.zeros(n, bool)
    want = set()
    for k in range(1, n_t):
        a, b = xy[k - 1], xy[k]
        rel = pop.positions_enu_m[k].astype(np.float64) - a
        t = np.clip(rel @ (b - a) / max(float((b - a) @ (b - a)), 1e-12), 0.0, 1.0)
        d = np.linalg.norm(rel - t[:, None] * (b - a), axis=1)
        inside = (d <= max(h[k], h[k - 1]) * np.tan(np.radians(30.0))) & bool(on[k] or on[k - 1])
        want |= {(k, int(i)) for i in np.flatnonzero(inside & ~was)}
        was = inside
    assert len(want) > 20
    assert set(zip(got.step.tolist(), got.person.tolist(), strict=True)) == want


def test_per_person_hazards_give_the_found_share_and_do_not_depend_on_the_chunking() -> None:
    rng = np.random.default_rng(3)
    n = 300
    start = rng.uniform(0.0, 1000.0, (n, 2))
    pos = np.stack([start, start + rng.normal(0.0, 40.0, (n, 2))]).astype(np.float32)
    people = WalkerTracks(np.array([0.0, 400.0]), pos, "test")
    times = np.arange(0.0, 400.0 + 1e-9, 2.0)
    searchers = [TimedTrack(np.array([0.0, 400.0]), np.array([[0.0, 500.0], [1000.0, 480.0]]), np.zeros(2))]
    population = moving_population(people, 0.0, times)
    passes = Passes.join(
        [searcher_passes(searchers, population, 30.0), uav_passes([_line(50.0, 8.0)], population, 60.0)]
    )
    p_uav = DetectionParams().uav_detection_probability
    hazard = hazard_per_person(passes, n, p_uav, 0.7)
    found = expected_found(passes, n, len(times), p_uav, 0.7).found_fraction[-1]
    assert np.mean(1.0 - np.exp(-hazard)) == pytest.approx(found, abs=1e-12)
    assert np.count_nonzero(hazard) > 10  # the sweep does meet people
    by_searchers = [searcher_hazard_per_person(searchers, people, 0.0, times, 30.0, 0.7, chunk=c) for c in (7, 1000)]
    assert np.array_equal(by_searchers[0], by_searchers[1])
    alone = hazard_per_person(searcher_passes(searchers, population, 30.0), n, p_uav, 0.7)
    assert np.allclose(by_searchers[0], alone)


def test_people_read_from_their_snapshots_have_exactly_the_passes_of_people_laid_on_the_grid() -> None:
    rng = np.random.default_rng(8)
    n, times = 400, np.arange(0.0, 1500.0 + 1e-9, 2.0)
    snapshots = np.arange(0.0, 2400.0 + 1, 60.0)  # since the LKP; the search starts 600 s after it
    walk = np.cumsum(rng.normal(0.0, 25.0, (len(snapshots), n, 2)), axis=0) + rng.uniform(100, 900, (1, n, 2))
    people = WalkerTracks(snapshots, walk.astype(np.float32), "walk")
    corners = rng.uniform(100, 900, (12, 2))
    legs = np.linalg.norm(np.diff(corners, axis=0), axis=1)
    uav = TimedTrack(100.0 + np.r_[0.0, np.cumsum(legs)] / 10.0, corners, rng.uniform(20.0, 100.0, 12))
    walker = TimedTrack(np.array([0.0, 1500.0]), np.array([[50.0, 500.0], [950.0, 520.0]]), np.zeros(2))
    eager, lazy = moving_population(people, 600.0, times), snapshot_population(people, 600.0, times)
    steps, who = np.arange(0, len(times), 7), np.arange(0, n, 3)
    assert np.array_equal(eager.at(steps, who), lazy.at(steps, who))
    for got, want in ((uav_passes([uav], lazy, 60.0), uav_passes([uav], eager, 60.0)),
                      (searcher_passes([walker], lazy, 30.0), searcher_passes([walker], eager, 30.0))):  # fmt: skip
        assert len(want.step) > 20
        assert np.array_equal(got.step, want.step) and np.array_equal(got.person, want.person)
        assert np.array_equal(got.alt_agl_m, want.alt_agl_m)
