"""The real-terrain DEM: matplotlib's SRTM sample cropped to a GeoTIFF, and the committed copy of it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import rasterio

from gcs.cli import main
from gcs.config.load import SCENARIO_DIR
from gcs.errors import DemError
from gcs.geo.sample_dem import (
    REAL_SCENARIO_WINDOW,
    PixelWindow,
    crop,
    load_sample,
    window_transform,
    write_sample_geotiff,
)

COMMITTED = SCENARIO_DIR / "real_dem.tif"
# The window's highest pixel: row 251, col 189 of the sample; SRTM puts pixel centres on whole multiples of
# 3 arc-seconds (36.52333 deg = 43828 x 3", -84.25583 deg = -101107 x 3").
SUMMIT_LON_LAT_DEG = (-84.255833333333, 36.523333333333)
SUMMIT_M = 1040


def test_sample_extent_is_outer_pixel_edges_with_row_0_north() -> None:
    s = load_sample()
    assert s.elevation_m.shape == (344, 403)
    assert s.north_deg == pytest.approx(36.73291667, abs=1e-8)  # the npz's "ymin": its *northern* edge
    assert s.west_deg == pytest.approx(-84.41375, abs=1e-8)
    # Edges lie half a pixel off the 3" lattice that SRTM pixel centres sit on.
    assert (s.north_deg * 1200.0) % 1.0 == pytest.approx(0.5, abs=1e-6)
    assert (s.west_deg * 1200.0) % 1.0 == pytest.approx(0.5, abs=1e-6)


def test_geotiff_is_north_up_and_places_a_known_pixel(tmp_path: Path) -> None:
    path = write_sample_geotiff(tmp_path / "dem.tif")
    sample = load_sample()
    with rasterio.open(path) as ds:
        assert ds.transform.e < 0 and ds.transform.b == ds.transform.d == 0.0  # north-up, no rotation
        assert ds.crs.to_epsg() == 9707  # WGS 84 + EGM96 height (EPSG:4326+5773)
        assert ds.tags()["vertical_datum"] == "EGM96"
        row, col = ds.index(*SUMMIT_LON_LAT_DEG)
        assert (row, col) == (251 - REAL_SCENARIO_WINDOW.row_north, 189 - REAL_SCENARIO_WINDOW.col_west)
        assert ds.xy(row, col) == pytest.approx(SUMMIT_LON_LAT_DEG, abs=1e-9)  # the pixel's centre
        assert next(ds.sample([SUMMIT_LON_LAT_DEG]))[0] == SUMMIT_M
        heights = ds.read(1)
        assert int(heights.max()) == SUMMIT_M
        # Row 0 of the file is the window's northern row of the sample (the npz's ymin side), not its southern.
        assert np.array_equal(heights[0], sample.elevation_m[REAL_SCENARIO_WINDOW.row_north, 124:193])
        assert ds.bounds.top == pytest.approx(sample.north_deg - 224 / 1200.0, abs=1e-12)


def test_committed_geotiff_equals_a_fresh_conversion_through_the_cli(tmp_path: Path) -> None:
    fresh = tmp_path / "fresh.tif"
    assert main(["sample-dem", "--out", str(fresh)]) == 0
    with rasterio.open(COMMITTED) as old, rasterio.open(fresh) as new:
        assert np.array_equal(old.read(1), new.read(1)) and old.dtypes == new.dtypes
        assert old.transform == new.transform and old.crs == new.crs and old.nodata == new.nodata
        assert old.tags() == new.tags()
    # (with the same GDAL the files are byte-identical too; across GDAL versions only values are promised)


def test_crop_keeps_the_sample_values_exactly() -> None:
    s = load_sample()
    w = PixelWindow(10, 20, 3, 4)
    assert np.array_equal(crop(s, w), s.elevation_m[10:13, 20:24])
    t = window_transform(s, w)
    assert (t.c, t.f) == pytest.approx((s.west_deg + 20 / 1200.0, s.north_deg - 10 / 1200.0), abs=1e-12)


@pytest.mark.parametrize("window", [PixelWindow(340, 0, 10, 10), PixelWindow(0, 400, 5, 5), PixelWindow(0, 0, 1, 5)])
def test_a_window_outside_the_sample_is_refused(window: PixelWindow) -> None:
    with pytest.raises(DemError, match="does not fit"):
        crop(load_sample(), window)


def test_a_sample_with_south_up_rows_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "flipped.npz"
    np.savez(
        path, elevation=np.zeros((4, 5), dtype=np.int16), dx=1 / 1200, dy=1 / 1200,
        xmin=-84.0, xmax=-84.0 + 5 / 1200, ymin=36.0, ymax=36.0 + 4 / 1200,
    )  # fmt: skip
    with pytest.raises(DemError, match="ymin is the north edge"):
        load_sample(path)
