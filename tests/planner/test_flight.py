"""Sorties in the wind: ground speeds, air time, the length budget bound, turn radii, separation, the fit loop."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from planner import bezier
from planner.dubins import lanes_chain
from planner.errors import InfeasibleRequestError, NoFeasiblePathError, SortieTooLongError
from planner.fillet import fillet_chain
from planner.flight import (
    VehicleLimits,
    Wind,
    ground_speeds_m_s,
    min_turn_radii_m,
    path_length_budget_m,
    sortie_timing,
)
from planner.grid import GridSpec
from planner.safety import FlightRules, check_path
from planner.scenario import UavSpec
from planner.separation import conflicts, flight_track, stagger_launches
from planner.sortie import sortie_length_budget_m
from tests.conftest import plane_terrain

FLAT = VehicleLimits(max_climb_m_s=3.0, max_descent_m_s=2.0)


def _unit(deg: float) -> np.ndarray:
    """Heading ``deg`` clockwise from north as an ENU unit vector."""
    return np.array([[math.sin(math.radians(deg)), math.cos(math.radians(deg))]])


def test_ground_speed_is_airspeed_less_a_head_wind_plus_a_tail_wind_and_pythagoras_across() -> None:
    wind = Wind(4.0, from_deg=0.0)  # from the north: blows south
    assert ground_speeds_m_s(_unit(0.0), 10.0, wind)[0] == pytest.approx(6.0)
    assert ground_speeds_m_s(_unit(180.0), 10.0, wind)[0] == pytest.approx(14.0)
    assert ground_speeds_m_s(_unit(90.0), 10.0, wind)[0] == pytest.approx(math.sqrt(100 - 16))
    assert ground_speeds_m_s(_unit(37.0), 10.0, Wind())[0] == pytest.approx(10.0)


def test_no_headway_into_a_wind_stronger_than_the_airspeed() -> None:
    wind = Wind(12.0, from_deg=90.0)  # from the east
    assert ground_speeds_m_s(_unit(90.0), 10.0, wind)[0] == 0.0
    pts = np.array([[0.0, 0.0, 100.0], [50.0, 0.0, 100.0], [100.0, 0.0, 100.0]])
    timing = sortie_timing(pts, 30.0, 30.0, 10.0, wind, FLAT)
    assert timing.stalled_at == 0 and math.isinf(timing.sortie_s)


def _polyline_amsl(xy: np.ndarray, z_m: float = 500.0) -> np.ndarray:
    return np.column_stack([xy, np.full(len(xy), z_m)])


@pytest.mark.parametrize("seed", range(6))
def test_any_level_path_of_the_budgeted_length_fits_its_air_time(seed: int) -> None:
    rng = np.random.default_rng(seed)
    wind = Wind(float(rng.uniform(0, 9)), float(rng.uniform(0, 360)))
    start, end = rng.uniform(0, 1000, 2), rng.uniform(0, 1000, 2)
    air_s = 600.0
    budget = path_length_budget_m(air_s, 10.0, wind, start, end)
    # a random walk from start to end, rescaled to exactly the budgeted horizontal length
    inner = rng.uniform(-800, 1800, (int(rng.integers(2, 12)), 2))
    xy = np.vstack([start, inner, end])
    seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    if seg.sum() > budget:  # shrink the detour towards the straight line until it fits
        t = np.linspace(0, 1, len(xy))[:, None]
        straight = start + t * (end - start)
        lo, hi = 0.0, 1.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            trial = straight + mid * (xy - straight)
            lo, hi = (mid, hi) if np.linalg.norm(np.diff(trial, axis=0), axis=1).sum() <= budget else (lo, mid)
        xy = straight + lo * (xy - straight)
    timing = sortie_timing(_polyline_amsl(xy), 0.0, 0.0, 10.0, wind, FLAT)
    assert timing.path_s <= air_s + 1e-6


def test_the_bound_is_tight_for_an_out_and_back_along_the_wind() -> None:
    wind = Wind(5.0, from_deg=270.0)  # from the west: blows east
    budget = path_length_budget_m(300.0, 10.0, wind, np.zeros(2), np.zeros(2))
    xy = np.array([[0.0, 0.0], [budget / 2, 0.0], [0.0, 0.0]])
    assert sortie_timing(_polyline_amsl(xy), 0, 0, 10.0, wind, FLAT).path_s == pytest.approx(300.0, rel=1e-9)
    with pytest.raises(InfeasibleRequestError, match="cannot fly in a 10 m/s wind"):
        path_length_budget_m(300.0, 10.0, Wind(10.0), np.zeros(2), np.zeros(2))


def test_a_multirotor_slows_for_steep_terrain_and_takeoff_and_landing_are_counted() -> None:
    xy = np.column_stack([np.linspace(0, 100, 101), np.zeros(101)])
    climb = np.column_stack([xy, np.linspace(500, 600, 101)])  # 100 m up over 100 m: 1:1
    timing = sortie_timing(climb, 30.0, 45.0, 10.0, Wind(), FLAT)
    assert timing.path_s == pytest.approx(100.0 / FLAT.max_climb_m_s)
    assert timing.takeoff_s == pytest.approx(10.0) and timing.landing_s == pytest.approx(22.5)
    fixed = replace(FLAT, min_turn_radius_m=50.0)
    assert sortie_timing(climb, 30.0, 45.0, 10.0, Wind(), fixed).path_s == pytest.approx(10.0)


def test_turn_radius_of_a_bezier_arc_and_of_a_corner() -> None:
    r = 80.0
    k = 4.0 / 3.0 * math.tan(math.pi / 8)  # quarter circle as one cubic
    arc = np.array([[r, 0, 50], [r, k * r, 50], [k * r, r, 50], [0, r, 50]], dtype=float)
    radii = min_turn_radii_m(arc)
    assert radii.min() == pytest.approx(r, rel=0.025) and radii.max() == pytest.approx(
        r, rel=0.025
    )  # a cubic is not quite a circle
    corner = bezier.polyline_to_chain(np.array([[0, 0, 50], [100, 0, 50], [100, 100, 50]], dtype=float))
    assert min_turn_radii_m(corner).min() < 20.0


def _uav(endurance_s: float, limits: VehicleLimits = FLAT, budget_m: float = 1e5) -> UavSpec:
    return UavSpec("u1", np.array([10.0, 10.0]), np.array([10.0, 10.0]), 10.0, budget_m, endurance_s, 0.2, limits)


def _rules() -> FlightRules:
    return FlightRules((-100.0, 1100.0, -100.0, 1100.0), np.zeros((0, 2)), np.zeros(0), 15.0, 120.0)


def test_check_path_flags_a_sortie_the_wind_makes_too_long_and_a_fixed_wing_corner() -> None:
    terrain = plane_terrain(GridSpec.from_extent(1000.0, 1000.0, 10.0), 0.0, 0.0)  # elevation clamps outside
    loop = np.array([[10, 10, 40], [900, 10, 40], [900, 900, 40], [10, 900, 40], [10, 10, 40]], dtype=float)
    cp = bezier.polyline_to_chain(loop)
    calm = check_path(_uav(600.0), cp, _rules(), terrain, Wind())
    assert calm.ok, calm.problems  # 3.6 km at 10 m/s + 8 s takeoff + 20 s landing < 480 s
    windy = check_path(_uav(600.0), cp, _rules(), terrain, Wind(8.0, 90.0))
    assert windy.over_air_time and "exceeds the endurance" in windy.problems[0]
    assert windy.sortie_time_s > calm.sortie_time_s
    box = bezier.polyline_to_chain(np.array([[10, 10, 40], [110, 10, 40], [110, 110, 40], [10, 10, 40]], dtype=float))
    fixed = check_path(_uav(600.0, replace(FLAT, min_turn_radius_m=60.0)), box, _rules(), terrain, Wind())
    assert [p for p in fixed.problems if "radius" in p] and check_path(_uav(600.0), box, _rules(), terrain).ok


def test_sortie_length_budget_refuses_a_sortie_that_cannot_reach_recovery() -> None:
    uav = replace(_uav(120.0), end_enu_m=np.array([990.0, 990.0]))
    with pytest.raises(InfeasibleRequestError, match="u1"):
        sortie_length_budget_m(uav, Wind(), 60.0)
    assert sortie_length_budget_m(_uav(600.0), Wind(), 60.0) == pytest.approx(10.0 * (480.0 - 20.0 - 30.0))


def _track(uav_id: str, xy: np.ndarray, alt_m: float = 540.0, limits: VehicleLimits = FLAT):  # type: ignore[no-untyped-def]
    pts = np.column_stack([xy, np.full(len(xy), alt_m)])
    timing = sortie_timing(pts, alt_m - 500.0, alt_m - 500.0, 10.0, Wind(), limits)
    return flight_track(uav_id, pts, timing.times_s, timing.landing_s, (500.0, 500.0), limits)


def test_two_uavs_from_one_staging_point_are_staggered_and_then_keep_apart() -> None:
    out = np.array([[0.0, 0.0], [0.0, 500.0], [0.0, 0.0]])
    a, b = _track("a", out), _track("b", out)
    assert conflicts([a, b], [0.0, 0.0])  # the same path at the same time
    delays = stagger_launches([a, b], 30.0)
    assert delays[0] == 0.0 and delays[1] >= 30.0
    assert not conflicts([a, b], delays)


def test_uavs_far_apart_launch_together() -> None:
    a = _track("a", np.array([[0.0, 0.0], [0.0, 500.0]]))
    b = _track("b", np.array([[300.0, 0.0], [300.0, 500.0]]))
    assert stagger_launches([a, b], 30.0) == [0.0, 0.0]


def test_crossing_paths_are_separated_by_height_layers_only() -> None:
    east = _track("east", np.array([[-300.0, 250.0], [300.0, 250.0]]), alt_m=600.0)  # at x = 0 after 63.3 s
    layered = _track("north", np.array([[0.0, -50.0], [0.0, 550.0]]), alt_m=540.0)  # at y = 250 after 43.3 s
    same = _track("north", np.array([[0.0, -50.0], [0.0, 550.0]]), alt_m=600.0)  # at y = 250 after 63.3 s
    assert not conflicts([east, layered], [0.0, 20.0])
    clash = conflicts([east, same], [0.0, 0.0])
    assert len(clash) == 1 and clash[0].horizontal_m < 30.0 and clash[0].vertical_m < 15.0
    assert 55.0 < clash[0].time_s < 70.0


def test_stagger_gives_up_with_the_pair_named() -> None:
    loop = np.array([[0.0, 0.0], [0.0, 500.0], [0.0, 0.0]])
    never = replace(FLAT, min_separation_m=5000.0)
    with pytest.raises(NoFeasiblePathError, match="a and b"):
        stagger_launches([_track("a", loop, limits=never), _track("b", loop, limits=never)], 1.0)


def test_sortie_too_long_error_carries_factors() -> None:
    err = SortieTooLongError("too long", {"u1": 0.9})
    assert isinstance(err, NoFeasiblePathError) and err.factors == {"u1": 0.9}


@pytest.mark.parametrize("seed", range(3))
def test_dubins_paths_join_any_lanes_from_and_back_to_a_staging_point_at_the_radius(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(100):
        home, a, c = rng.uniform(-400, 400, (3, 2))
        ta, tc = rng.uniform(-math.pi, math.pi, 2)
        b = a + 80.0 * np.array([math.cos(ta), math.sin(ta)])
        d = c + 80.0 * np.array([math.cos(tc), math.sin(tc)])
        cp = lanes_chain(np.array([home, a, b, c, d, home]), 40.0, 50.0)
        assert np.allclose(cp[0, :2], home) and np.allclose(cp[-1, :2], home)
        assert min_turn_radii_m(cp).min() >= 50.0
        pts = bezier.sample_uniform(cp, 200)[:, :2]
        for p in (a, b, c, d):  # the lanes' ends are flown through
            assert np.linalg.norm(pts - p, axis=1).min() < 0.5


def test_lanes_chain_flies_each_lane_straight_and_in_full() -> None:
    lanes = np.array([[0.0, 0.0], [100.0, 0.0], [500.0, 0.0], [500.0, 46.0], [100.0, 46.0], [0.0, 0.0]])
    cp = lanes_chain(lanes, 40.0, 60.0)
    segs = bezier.segments(cp)[:, :, :2]
    for a, b in ((lanes[1], lanes[2]), (lanes[3], lanes[4])):
        lane = [k for k, seg in enumerate(segs) if np.allclose(seg[0], a) and np.allclose(seg[3], b)]
        assert len(lane) == 1  # one straight piece from end to end: its handles on the line between them
        u = (b - a) / np.linalg.norm(b - a)
        offsets = segs[lane[0]] - a
        assert np.allclose(offsets[:, 0] * u[1] - offsets[:, 1] * u[0], 0.0, atol=1e-9)
    assert min_turn_radii_m(cp).min() >= 60.0


def test_fillet_rounds_corners_at_the_radius_and_refuses_legs_too_short() -> None:
    route = np.array([[0, 0, 40], [300, 0, 40], [300, 200, 40], [0, 200, 40], [0, 400, 50]], dtype=float)
    cp = fillet_chain(route, 60.0)
    assert bezier.is_c1(cp) and min_turn_radii_m(cp).min() >= 60.0
    assert np.allclose(cp[0], route[0]) and np.allclose(cp[-1], route[-1])
    with pytest.raises(NoFeasiblePathError, match="too short"):
        fillet_chain(np.array([[0, 0, 40], [300, 0, 40], [300, 46, 40], [0, 46, 40]], dtype=float), 60.0)
