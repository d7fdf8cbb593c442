"""Shared fixtures: seeded generators, small terrains and scenarios."""

from __future__ import annotations

import numpy as np
import pytest

from planner.grid import GridSpec
from planner.scenario import GeoOrigin, Scenario, SearchTiming, Sector
from planner.synthetic_terrain import SyntheticTerrainParams, generate_terrain
from planner.terrain import Terrain


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)


def plane_terrain(grid: GridSpec, slope_x: float, slope_y: float, base_m: float = 500.0) -> Terrain:
    """A tilted plane ``z = base + slope_x * x + slope_y * y`` sampled at cell centres."""
    xx, yy = np.meshgrid(grid.x_centres_m(), grid.y_centres_m())
    return Terrain(grid, base_m + slope_x * xx + slope_y * yy)


@pytest.fixture
def small_terrain() -> Terrain:
    grid = GridSpec.from_extent(400.0, 400.0, 10.0)
    return generate_terrain(grid, SyntheticTerrainParams(600.0, 40.0, 3.8, 600.0), np.random.default_rng(7))


@pytest.fixture
def small_scenario(small_terrain: Terrain) -> Scenario:
    square = np.array([[0.0, 0.0], [200.0, 0.0], [200.0, 400.0], [0.0, 400.0]])
    sector = Sector("A", square, np.array([10.0, 10.0]), np.array([190.0, 390.0]), 2, 1.4)
    return Scenario(
        "small",
        GeoOrigin(37.2, -80.58),
        small_terrain,
        np.array([200.0, 200.0]),
        sectors=(sector,),
        timing=SearchTiming(600.0, 1800.0),
    )
