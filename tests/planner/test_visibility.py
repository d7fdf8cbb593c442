"""Routes round no-fly cylinders by the corner graph: exact leg checks, near-taut length, area and overlaps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.errors import NoFeasiblePathError
from planner.paths import plan_leg
from planner.rrt import RrtParams
from planner.safety import FlightRules
from planner.visibility import SIDES, level_route, segments_clear

FloatArray = np.ndarray


def rules(centres: list[list[float]], radii: list[float], north_m: float = 400.0) -> FlightRules:
    extent = (0.0, 400.0, 0.0, north_m)
    return FlightRules(extent, np.array(centres).reshape(-1, 2), np.array(radii), 15.0, 120.0)


def dense(route: FloatArray, step_m: float = 0.5) -> FloatArray:
    pieces = []
    for a, b in zip(route[:-1], route[1:], strict=True):
        n = max(2, int(np.ceil(np.linalg.norm(b[:2] - a[:2]) / step_m)) + 1)
        pieces.append(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a))
    return np.vstack(pieces)


def length(route: FloatArray) -> float:
    return float(np.linalg.norm(np.diff(route[:, :2], axis=0), axis=1).sum())


def test_the_exact_leg_check_agrees_with_fine_samples() -> None:
    r = rules([[150.0, 200.0], [260.0, 120.0]], [40.0, 25.0])
    rng = np.random.default_rng(3)
    a, b = rng.uniform(-20.0, 420.0, (400, 2)), rng.uniform(-20.0, 420.0, (400, 2))
    exact = segments_clear(a, b, r)
    sampled = np.array([r.valid_points(dense(np.column_stack([np.vstack([p, q]), [50.0, 50.0]]), 0.05)).all()
                        for p, q in zip(a, b, strict=True)])  # fmt: skip
    assert 50 < exact.sum() < 350  # both kinds of segment are drawn
    assert np.array_equal(exact, sampled)


def test_a_route_round_one_zone_keeps_the_margin_and_is_nearly_taut() -> None:
    r = rules([[200.0, 200.0]], [50.0])
    a, b = np.array([200.0, 60.0, 40.0]), np.array([200.0, 340.0, 70.0])
    route = level_route(a, b, r)
    assert route is not None and np.allclose(route[0], a) and np.allclose(route[-1], b)
    assert r.valid_points(dense(route)).all()
    assert r.nfz_clearance_m(dense(route)).min() >= r.margin_m
    # the taut path round the circle grown by the margin: two tangents and the arc between their points
    big_r, d = 50.0 + r.margin_m, 140.0
    taut = 2.0 * math.sqrt(d * d - big_r * big_r) + big_r * (math.pi - 2.0 * math.acos(big_r / d))
    assert taut < length(route) < taut * (1.0 / math.cos(math.pi / SIDES)) + 2.0
    heights = route[:, 2]
    assert np.all(np.diff(heights) >= 0) and heights.min() == 40.0 and heights.max() == 70.0


def test_overlapping_zones_are_skirted_together() -> None:
    r = rules([[180.0, 200.0], [230.0, 200.0]], [40.0, 40.0])
    route = level_route(np.array([205.0, 80.0, 40.0]), np.array([205.0, 320.0, 40.0]), r)
    assert route is not None and r.valid_points(dense(route)).all()
    assert length(route) > 240.0 + 40.0  # round both, not through the gap they close


def test_a_zone_that_cuts_the_area_in_two_leaves_no_route() -> None:
    r = rules([[200.0, 100.0]], [95.0], north_m=200.0)  # the margin closes the 5 m gaps to the area's edges
    a, b = np.array([20.0, 100.0, 40.0]), np.array([380.0, 100.0, 40.0])
    assert level_route(a, b, r) is None
    with pytest.raises(NoFeasiblePathError):
        plan_leg(a, b, r, RrtParams(max_iterations=200), np.random.default_rng(0))


def test_a_clear_leg_is_straight_and_plan_leg_takes_the_corner_route() -> None:
    r = rules([[200.0, 200.0]], [50.0])
    a, b = np.array([20.0, 20.0, 40.0]), np.array([380.0, 60.0, 40.0])
    assert np.array_equal(level_route(a, b, r), np.vstack([a, b]))
    c = np.array([200.0, 340.0, 40.0])
    leg = plan_leg(np.array([200.0, 60.0, 40.0]), c, r, RrtParams(), np.random.default_rng(0))
    assert np.array_equal(leg, level_route(np.array([200.0, 60.0, 40.0]), c, r))  # deterministic, no RRT
