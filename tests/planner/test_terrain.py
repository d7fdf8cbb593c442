from __future__ import annotations

import numpy as np
import pytest

from planner.errors import InvalidScenarioError
from planner.grid import GridSpec
from planner.synthetic_terrain import SyntheticTerrainParams, generate_terrain
from planner.terrain import Terrain
from tests.conftest import plane_terrain


def test_bilinear_lookup_is_exact_on_a_plane_and_gradient_is_its_slope(rng: np.random.Generator) -> None:
    grid = GridSpec.from_extent(300.0, 200.0, 10.0)
    terrain = plane_terrain(grid, 0.05, -0.02)
    pts = rng.uniform([5.0, 5.0], [295.0, 195.0], (200, 2))
    expected = 500.0 + 0.05 * pts[:, 0] - 0.02 * pts[:, 1]
    assert np.allclose(terrain.elevation_at(pts), expected, atol=1e-9)
    assert np.allclose(terrain.gradient_at(pts), [0.05, -0.02], atol=1e-9)
    assert np.allclose(terrain.slope_deg_at(pts), np.degrees(np.arctan(np.hypot(0.05, 0.02))))


def test_lookup_beyond_the_grid_is_clamped_to_the_edge() -> None:
    grid = GridSpec.from_extent(100.0, 100.0, 10.0)
    terrain = plane_terrain(grid, 0.1, 0.0)
    inside_edge = terrain.elevation_at(np.array([[95.0, 50.0]]))
    assert terrain.elevation_at(np.array([[500.0, 50.0]]))[0] == pytest.approx(inside_edge[0])


def test_synthetic_terrain_is_seeded_and_has_the_requested_relief() -> None:
    grid = GridSpec.from_extent(400.0, 400.0, 10.0)
    params = SyntheticTerrainParams(600.0, 40.0, 3.8, 600.0)
    a = generate_terrain(grid, params, np.random.default_rng(3))
    b = generate_terrain(grid, params, np.random.default_rng(3))
    c = generate_terrain(grid, params, np.random.default_rng(4))
    assert np.array_equal(a.elevation_amsl_m, b.elevation_amsl_m)
    assert not np.allclose(a.elevation_amsl_m, c.elevation_amsl_m)
    z = a.elevation_amsl_m
    assert z.max() - z.min() == pytest.approx(40.0)
    assert z.mean() == pytest.approx(600.0, abs=1e-6)
    # Hills and valleys, not white noise: neighbouring cells are strongly correlated.
    assert np.corrcoef(z[:, :-1].ravel(), z[:, 1:].ravel())[0, 1] > 0.95


def test_terrain_rejects_nodata_and_wrong_shapes() -> None:
    grid = GridSpec.from_extent(100.0, 100.0, 10.0)
    z = np.zeros(grid.shape)
    z[3, 4] = np.nan
    with pytest.raises(InvalidScenarioError, match="NaN"):
        Terrain(grid, z)
    with pytest.raises(InvalidScenarioError, match="shape"):
        Terrain(grid, np.zeros((3, 3)))


@pytest.mark.parametrize("resolution", [-10.0, 0.0, float("nan")])
def test_grid_rejects_non_positive_resolution(resolution: float) -> None:
    with pytest.raises(InvalidScenarioError, match="resolution_m"):
        GridSpec.from_extent(400.0, 400.0, resolution)


def test_flat_index_maps_cell_centres_and_rejects_outside_points() -> None:
    grid = GridSpec(100.0, 200.0, 5.0, 4, 3)
    centres = grid.cell_centres_enu_m()
    assert np.array_equal(grid.flat_index(centres), np.arange(12))
    assert np.array_equal(grid.flat_index(np.array([[99.0, 201.0], [121.0, 201.0], [110.0, 215.0]])), [-1, -1, 11 - 1])
