"""``terrain.tif`` as the planner writes it: real GeoTIFF bytes through rasterio, back onto its own grid."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import rasterio
from rasterio.warp import Resampling, calculate_default_transform, reproject

from gcs.errors import DemError
from gcs.geo.dem import read_dem_native, write_terrain_geotiff
from gcs.geo.geodetic import LocalFrame
from gcs.geo.geotiff import north_up_transform
from tests.gcs import mission_helpers as mh


def test_terrain_geotiff_round_trip_keeps_grid_and_heights(tmp_path: Path):
    terrain = mh.terrain(3, size_m=600.0, resolution_m=5.0, relief_m=120.0)
    frame = LocalFrame(mh.ORIGIN)
    write_terrain_geotiff(tmp_path / "terrain.tif", terrain, frame)
    back = read_dem_native(tmp_path / "terrain.tif", frame, "EGM96")
    assert back.grid == terrain.grid
    assert back.vertical_datum == "EGM96"
    assert np.max(np.abs(back.elevation_amsl_m - terrain.elevation_amsl_m)) < 1e-3  # float32 storage


def test_dem_in_another_crs_is_warped_onto_a_grid_inside_it(tmp_path: Path):
    terrain = mh.terrain(3, size_m=600.0, resolution_m=10.0, relief_m=5.0)
    frame = LocalFrame(mh.ORIGIN)
    write_terrain_geotiff(tmp_path / "local.tif", terrain, frame)
    with rasterio.open(tmp_path / "local.tif") as src:
        transform, w, h = calculate_default_transform(src.crs, "EPSG:4326", src.width, src.height, *src.bounds)
        profile = {"driver": "GTiff", "width": w, "height": h, "count": 1, "dtype": "float32",
                   "crs": "EPSG:4326", "transform": transform, "nodata": np.nan}  # fmt: skip
        with rasterio.open(tmp_path / "wgs84.tif", "w", **profile) as dst:
            reproject(rasterio.band(src, 1), rasterio.band(dst, 1), resampling=Resampling.bilinear)
    back = read_dem_native(tmp_path / "wgs84.tif", frame, "EGM96")
    x0, x1, y0, y1 = back.grid.extent_m
    assert 0.0 < x0 < 20.0 and 580.0 < x1 <= 600.0 and 0.0 < y0 < 20.0 and 580.0 < y1 <= 600.0
    pts = back.grid.cell_centres_enu_m()
    assert np.max(np.abs(back.elevation_at(pts) - terrain.elevation_at(pts))) < 0.5  # two bilinear resamplings


def test_dem_without_crs_is_refused(tmp_path: Path):
    profile = {"driver": "GTiff", "width": 4, "height": 4, "count": 1, "dtype": "float32",
               "transform": north_up_transform(0.0, 40.0, 10.0)}  # fmt: skip
    with rasterio.open(tmp_path / "nocrs.tif", "w", **profile) as ds:
        ds.write(np.zeros((4, 4), dtype=np.float32), 1)
    with pytest.raises(DemError, match="no coordinate reference system"):
        read_dem_native(tmp_path / "nocrs.tif", LocalFrame(mh.ORIGIN), "EGM96")
