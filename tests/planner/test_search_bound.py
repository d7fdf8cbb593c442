"""The optimal allocation of search effort (planner.search_bound): water-filling and the bound it gives."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.evaluate import DetectionParams
from planner.search_bound import (
    allocation_bound,
    best_effort_altitude,
    hazard_area_per_m,
    team_effort,
    water_fill,
)

CELL_M = 10.0
CURVE = DetectionParams().uav_detection_probability


def _belief(rng: np.random.Generator, n: int = 3000) -> tuple[np.ndarray, np.ndarray]:
    """Points clustered about the origin (a spread of densities) and a searchers' hazard on each."""
    xy = rng.normal(0.0, 60.0, (n, 2)) * rng.choice([0.4, 1.0, 2.5], size=(n, 1))
    return xy, rng.exponential(0.3, n) * (rng.random(n) < 0.4)


def _found(xy: np.ndarray, hazard: np.ndarray, z_of: dict[tuple[int, int], float]) -> float:
    """The judged found fraction of an allocation given as hazard per cell index (the definition, spelled out)."""
    cells = [tuple(c) for c in np.floor(xy / CELL_M).astype(int)]
    z = np.array([z_of.get(c, 0.0) for c in cells])
    return float(np.mean(1.0 - np.exp(-hazard - z)))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_water_fill_spends_exactly_the_effort_and_follows_the_density(seed: int) -> None:
    rng = np.random.default_rng(seed)
    w = rng.exponential(1.0, 400) * (rng.random(400) < 0.8)
    for effort in (1.0, 300.0, 5e4, 1e7):
        z = water_fill(w, 25.0, effort)
        assert np.all(z >= 0)
        assert np.sum(z) * 25.0 == pytest.approx(effort, rel=1e-9)
        order = np.argsort(w)
        assert np.all(np.diff(z[order]) >= -1e-9)  # denser cells never get less
        assert np.all(z[w == 0] == 0)
        searched = z > 0
        # where searched, what is left unfound per m^2 is the same everywhere (the water level), and higher
        # than the density of every cell left out
        left = w[searched] * np.exp(-z[searched]) / 25.0
        assert np.ptp(left) <= 1e-9 * left.max()
        assert np.all(w[~searched] / 25.0 <= left.max() * (1 + 1e-9))


def test_water_fill_with_no_effort_or_no_weight_searches_nothing() -> None:
    assert np.all(water_fill(np.array([1.0, 2.0, 0.5]), 4.0, 0.0) == 0)
    assert np.all(water_fill(np.zeros(5), 4.0, 10.0) == 0)
    assert water_fill(np.zeros(0), 4.0, 10.0).shape == (0,)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_the_bound_beats_every_uniform_allocation_of_the_same_effort(seed: int) -> None:
    rng = np.random.default_rng(seed)
    xy, hazard = _belief(rng)
    effort = float(rng.uniform(2e3, 6e4))
    bound = allocation_bound(xy, np.exp(-hazard), xy, hazard, effort, CELL_M)
    cells = sorted(set(tuple(c) for c in np.floor(xy / CELL_M).astype(int)))
    for _ in range(20):
        k = int(rng.integers(1, len(cells)))
        chosen = [cells[i] for i in rng.choice(len(cells), size=k, replace=False)]
        uniform = dict.fromkeys(chosen, effort / (k * CELL_M**2))
        assert bound.found_fraction >= _found(xy, hazard, uniform) - 1e-12
    # and the allocation it found is what it reports
    assert 0 < bound.covered_area_m2 <= len(cells) * CELL_M**2


def test_zero_effort_leaves_the_searchers_only_and_more_effort_never_finds_less() -> None:
    rng = np.random.default_rng(5)
    xy, hazard = _belief(rng)
    judged_xy, judged_hazard = _belief(rng, 1000)
    none = allocation_bound(xy, np.exp(-hazard), judged_xy, judged_hazard, 0.0, CELL_M)
    assert none.found_fraction == pytest.approx(np.mean(1.0 - np.exp(-judged_hazard)))
    assert none.covered_area_m2 == 0.0
    found = [
        allocation_bound(xy, np.exp(-hazard), judged_xy, judged_hazard, e, CELL_M).found_fraction
        for e in (0.0, 1e2, 1e3, 1e4, 1e5, 1e6)
    ]
    assert all(b >= a - 1e-12 for a, b in zip(found, found[1:], strict=False))
    assert found[-1] > found[0]


def test_no_effort_reaches_outside_the_extent() -> None:
    rng = np.random.default_rng(7)
    xy, hazard = _belief(rng)
    extent = (-50.0, 50.0, -50.0, 50.0)
    inside = np.all(np.abs(xy) <= 50.0, axis=1)
    b = allocation_bound(xy, np.exp(-hazard), xy[~inside], hazard[~inside], 1e5, CELL_M, extent)
    assert b.found_fraction == pytest.approx(np.mean(1.0 - np.exp(-hazard[~inside])))
    assert b.covered_area_m2 <= 100.0 * 100.0 + 4 * 100.0 * CELL_M  # the extent and its boundary cells


def test_the_best_effort_altitude_lays_down_the_most_hazard_area_in_the_band() -> None:
    heights = np.linspace(15.0, 120.0, 211)
    best = best_effort_altitude(15.0, 120.0, 60.0, CURVE)
    assert 15.0 <= best <= 120.0
    assert hazard_area_per_m(np.asarray([best]), 60.0, CURVE)[0] >= hazard_area_per_m(heights, 60.0, CURVE).max()
    # a band above the peak: its bottom; below the peak: its top
    assert best_effort_altitude(best + 10.0, 120.0, 60.0, CURVE) == best + 10.0
    assert best_effort_altitude(15.0, best - 10.0, 60.0, CURVE) == pytest.approx(best - 10.0)


def test_team_effort_is_path_length_times_swath_times_pass_hazard() -> None:
    h = 40.0
    p = float(CURVE(np.asarray([h]))[0])
    one = 2.0 * h * math.tan(math.radians(30.0)) * -math.log(1.0 - p)
    assert team_effort([1000.0, 500.0], h, 60.0, CURVE) == pytest.approx(1500.0 * one)
    assert team_effort([], h, 60.0, CURVE) == 0.0
