"""config/scenarios/real.toml: loads, builds on the committed SRTM crop, and its features lie where it says."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import rasterio

from gcs.config.load import SCENARIO_DIR, load_config
from gcs.planning.types import PlanningInputs
from gcs.planning.world import planning_inputs

REAL = SCENARIO_DIR / "real.toml"


@pytest.fixture(scope="module")
def inputs() -> PlanningInputs:
    return planning_inputs(load_config(REAL).scenario)


def test_real_scenario_reads_its_dem_relative_to_the_scenario_file(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.chdir(tmp_path)  # not the repository root: the path must not depend on the working directory
    terrain = load_config(REAL).scenario.terrain
    assert terrain.source == "geotiff" and terrain.vertical_datum == "EGM96"
    assert Path(terrain.geotiff_path) == SCENARIO_DIR / "real_dem.tif"


def test_origin_is_the_dem_windows_south_west_corner() -> None:
    cfg = load_config(REAL).scenario
    with rasterio.open(cfg.terrain.geotiff_path) as ds:
        assert cfg.origin.lon_deg == pytest.approx(ds.bounds.left, abs=1e-9)
        assert cfg.origin.lat_deg == pytest.approx(ds.bounds.bottom, abs=1e-9)


def test_terrain_on_the_grid_spans_the_dem_crop(inputs: PlanningInputs) -> None:
    scenario = inputs.scenario
    z = scenario.terrain.elevation_amsl_m
    assert scenario.grid.shape == (500, 500)
    assert scenario.terrain.vertical_datum == "EGM96"
    assert np.all(np.isfinite(z))
    # Bilinear resampling of the 405..1040 m crop stays inside its range and nearly reaches both ends.
    assert 405.0 <= z.min() < 406.0 and 1035.0 < z.max() <= 1040.0


def test_features_lie_where_the_scenario_says(inputs: PlanningInputs) -> None:
    s = inputs.scenario
    at = s.terrain.elevation_at
    assert at(s.lkp_enu_m[None, :])[0] < 425.0  # the trailhead on the confluence flat
    tower = next(z for z in s.no_fly_zones if z.zone_id == "summit-comms-tower")
    assert at(tower.centre_enu_m[None, :])[0] > 1035.0  # on the summit, the area's highest ground
    assert at(np.array([[1155.0, 785.0]]))[0] > 800.0  # the south-west hill: north-up rows (flipped, ~600 m)
    assert at(np.array([[2875.0, 4125.0]]))[0] < 450.0  # the north-east creek's fork
    for uav in s.uav_team.uavs:  # all three fly from the staging point and back, not from the LKP
        assert np.array_equal(uav.start_enu_m, uav.end_enu_m)
        assert np.array_equal(uav.start_enu_m, [800.0, 2600.0])
        assert 300.0 < float(np.linalg.norm(uav.start_enu_m - s.lkp_enu_m)) < 1000.0
        assert 3000.0 <= uav.path_length_budget_m <= 5000.0
    assert len(s.sectors) == 3 and all(sec.searcher_count == 2 for sec in s.sectors)
