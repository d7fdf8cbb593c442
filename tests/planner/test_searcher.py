"""Properties of the human-searcher model."""

from __future__ import annotations

import numpy as np
import pytest

from planner.errors import InvalidScenarioError
from planner.grid import GridSpec
from planner.scenario import Scenario, Sector
from planner.searcher import (
    SearcherDeviation,
    SearcherParams,
    deviated_searchers,
    sector_waypoints,
    simulate_searchers,
)
from planner.terrain import Terrain


def _visits_in_order(positions: np.ndarray, waypoints: np.ndarray, radius_m: float) -> bool:
    k = 0
    for p in positions:
        while k < len(waypoints) and np.linalg.norm(p - waypoints[k]) <= radius_m + 1e-9:
            k += 1
    return k == len(waypoints)


def test_searchers_visit_every_waypoint_in_order_and_end_at_the_exit(small_scenario: Scenario) -> None:
    params = SearcherParams()
    tracks = simulate_searchers(small_scenario.terrain, small_scenario.sectors, params)
    sector = small_scenario.sectors[0]
    assert len(tracks) == sector.searcher_count
    for track in tracks:
        assert track.completed
        assert _visits_in_order(track.positions_enu_m, track.waypoints_enu_m, params.capture_radius_m)
        assert np.allclose(track.positions_enu_m[-1], sector.exit_enu_m)
        assert np.allclose(track.positions_enu_m[0], sector.entry_enu_m)
        assert np.all(np.diff(track.times_s) > 0)
        speeds = np.linalg.norm(np.diff(track.positions_enu_m, axis=0), axis=1) / np.diff(track.times_s)
        assert speeds.max() <= 1.4 * 1.2  # Tobler's best downhill speed is 1.19 x nominal
        assert small_scenario.grid.contains(track.positions_enu_m).all()


def test_lanes_are_interleaved_between_searchers_and_cover_the_sector() -> None:
    square = np.array([[0.0, 0.0], [300.0, 0.0], [300.0, 600.0], [0.0, 600.0]])
    sector = Sector("S", square, np.array([5.0, 5.0]), np.array([295.0, 595.0]), 3, 1.2, lanes_per_searcher=3)
    routes = sector_waypoints(sector)
    assert len(routes) == 3
    lane_x = sorted(float(x) for r in routes for x in r[1:-1:2, 0])
    assert np.allclose(np.diff(lane_x), 300.0 / 9)  # 9 evenly spaced lanes across the 300 m width
    firsts = [r[1, 0] for r in routes]
    assert firsts == sorted(firsts) and firsts[0] < 300.0 / 9  # searcher k starts on lane k, near the entry
    for r in routes:
        assert np.allclose(r[0], sector.entry_enu_m) and np.allclose(r[-1], sector.exit_enu_m)
        lanes = r[1:-1].reshape(-1, 2, 2)
        assert np.allclose(lanes[:, 0, 0], lanes[:, 1, 0])  # lanes run along the long (north) axis


def _trench_terrain() -> Terrain:
    """Flat ground cut by a 20 m deep, steep-walled north-south trench at x = 150 m."""
    grid = GridSpec.from_extent(300.0, 300.0, 2.0)
    xx, _ = np.meshgrid(grid.x_centres_m(), grid.y_centres_m())
    depth = 20.0 * np.exp(-(((xx - 150.0) / 8.0) ** 2))
    return Terrain(grid, 500.0 - depth)


@pytest.mark.parametrize("tenacity, escapes", [(0.0, False), (10.0, True)])
def test_tenacity_lets_a_searcher_escape_a_steep_trench(tenacity: float, escapes: bool) -> None:
    terrain = _trench_terrain()
    assert terrain.slope_deg_grid().max() > 50.0
    box = np.array([[0.0, 0.0], [300.0, 0.0], [300.0, 300.0], [0.0, 300.0]])
    sector = Sector("T", box, np.array([60.0, 150.0]), np.array([240.0, 150.0]), 1, 1.4, lanes_per_searcher=1)
    params = SearcherParams(tenacity_deg_per_min=tenacity, max_duration_s=3600.0)
    # Walk straight across the trench: one lane perpendicular to it is the route.
    track = simulate_searchers(terrain, (sector,), params)[0]
    assert track.completed is escapes
    assert bool(track.positions_enu_m[:, 0].max() > 200.0) is escapes
    if not escapes:  # trapped: it fell into the trench and never climbed the far wall
        assert np.abs(track.positions_enu_m[-600:, 0] - 150.0).max() < 30.0


def test_gradient_mode_makes_searchers_skirt_a_steep_hill() -> None:
    grid = GridSpec.from_extent(400.0, 400.0, 5.0)
    xx, yy = np.meshgrid(grid.x_centres_m(), grid.y_centres_m())
    hill = 40.0 * np.exp(-((xx - 200.0) ** 2 + (yy - 200.0) ** 2) / (2 * 25.0**2))
    terrain = Terrain(grid, 500.0 + hill)
    box = np.array([[0.0, 0.0], [400.0, 0.0], [400.0, 400.0], [0.0, 400.0]])
    sector = Sector("H", box, np.array([200.0, 20.0]), np.array([200.0, 380.0]), 1, 1.4, lanes_per_searcher=1)
    straight = simulate_searchers(
        terrain, (sector,), SearcherParams(gradient_on_slope_deg=89.0, gradient_off_slope_deg=88.0)
    )[0]
    skirting = simulate_searchers(terrain, (sector,), SearcherParams(tenacity_deg_per_min=0.0))[0]
    summit_m = 40.0 + 500.0
    assert terrain.elevation_at(straight.positions_enu_m).max() > summit_m - 5.0
    assert terrain.elevation_at(skirting.positions_enu_m).max() < summit_m - 10.0
    assert skirting.completed


def _flat_sector_scenario() -> tuple[Terrain, tuple[Sector, ...]]:
    grid = GridSpec.from_extent(200.0, 400.0, 10.0)
    square = np.array([[0.0, 0.0], [200.0, 0.0], [200.0, 400.0], [0.0, 400.0]])
    return Terrain(grid, np.full(grid.shape, 500.0)), (Sector("A", square, [10.0, 10.0], [190.0, 390.0], 2, 1.4),)


def test_a_late_start_shifts_every_track_by_the_delay_and_changes_nothing_else() -> None:
    terrain, sectors = _flat_sector_scenario()
    params = SearcherParams()
    planned = simulate_searchers(terrain, sectors, params)
    late = deviated_searchers(terrain, sectors, params, SearcherDeviation(start_delay_s=600.0))
    for a, b in zip(planned, late, strict=True):
        assert np.allclose(b.times_s, a.times_s + 600.0)
        assert np.allclose(b.positions_enu_m, a.positions_enu_m)


def test_slower_walking_takes_longer_over_the_same_ground_and_faster_walking_less() -> None:
    terrain, sectors = _flat_sector_scenario()
    params = SearcherParams()
    planned = simulate_searchers(terrain, sectors, params)
    slow = deviated_searchers(terrain, sectors, params, SearcherDeviation(speed_factor=0.5))
    fast = deviated_searchers(terrain, sectors, params, SearcherDeviation(speed_factor=1.25))
    for a, s, f in zip(planned, slow, fast, strict=True):
        assert s.completed and f.completed
        assert s.times_s[-1] == pytest.approx(2.0 * a.times_s[-1], rel=0.02)
        assert f.times_s[-1] < a.times_s[-1]
        assert s.length_m == pytest.approx(a.length_m, rel=0.02)


def test_a_reversed_sector_order_walks_the_sector_from_its_exit_to_its_entry() -> None:
    terrain, sectors = _flat_sector_scenario()
    params = SearcherParams()
    planned = simulate_searchers(terrain, sectors, params)
    reversed_ = deviated_searchers(terrain, sectors, params, SearcherDeviation(sector_order="reversed"))
    for a, r in zip(planned, reversed_, strict=True):
        assert np.allclose(r.positions_enu_m[0], sectors[0].exit_enu_m)
        assert np.allclose(r.positions_enu_m[-1], sectors[0].entry_enu_m)
        assert r.length_m == pytest.approx(a.length_m, rel=0.1)  # the same lanes, the other way round


def test_a_bad_deviation_names_its_field() -> None:
    with pytest.raises(InvalidScenarioError) as err:
        SearcherDeviation(speed_factor=0.0)
    assert err.value.field == "speed_factor"
    with pytest.raises(InvalidScenarioError) as err:
        SearcherDeviation(sector_order="random")
    assert err.value.field == "sector_order"
