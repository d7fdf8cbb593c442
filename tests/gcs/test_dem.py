"""Real GeoTIFF bytes through rasterio, in a UTM CRS and in EPSG:4326, onto the planning grid."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import rasterio
from numpy.typing import NDArray
from pyproj import Transformer
from rasterio.transform import from_origin

from gcs.config.load import DEFAULT_SCENARIO, load_config
from gcs.errors import ConfigError, DemError
from gcs.geo.dem import read_dem_bytes, read_dem_file
from gcs.geo.geodetic import LocalFrame
from gcs.planning.world import build_terrain
from planner.grid import GridSpec
from planner.scenario import GeoOrigin

ORIGIN = GeoOrigin(37.1962, -80.5780)
GRID = GridSpec.from_extent(400.0, 300.0, 10.0)
Field = Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]


def _write_geotiff(
    path: Path, crs: str, field: Field, pixel: float, margin: float, nodata_mask: Callable | None = None
) -> None:
    """A north-up GeoTIFF in ``crs`` covering the grid plus ``margin`` (in CRS units), z = field(x, y)."""
    frame = LocalFrame(ORIGIN)
    corners = frame.to_wgs84_deg(np.array([[0.0, 0.0], [400.0, 0.0], [400.0, 300.0], [0.0, 300.0]]))
    to_crs = Transformer.from_crs("EPSG:4326", crs, always_xy=True)
    cx, cy = to_crs.transform(corners[:, 0], corners[:, 1])
    west, east = min(cx) - margin, max(cx) + margin
    south, north = min(cy) - margin, max(cy) + margin
    nx, ny = int(np.ceil((east - west) / pixel)), int(np.ceil((north - south) / pixel))
    xs = west + (np.arange(nx) + 0.5) * pixel
    ys = north - (np.arange(ny) + 0.5) * pixel
    xx, yy = np.meshgrid(xs, ys)
    z = field(xx, yy).astype(np.float32)
    if nodata_mask is not None:
        z[nodata_mask(xx, yy)] = -9999.0
    with rasterio.open(
        path, "w", driver="GTiff", width=nx, height=ny, count=1, dtype="float32", crs=crs,
        transform=from_origin(west, north, pixel, pixel), nodata=-9999.0,
    ) as ds:  # fmt: skip
        ds.write(z, 1)


def _cell_centres_in(crs: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    lonlat = LocalFrame(ORIGIN).to_wgs84_deg(GRID.cell_centres_enu_m())
    x, y = Transformer.from_crs("EPSG:4326", crs, always_xy=True).transform(lonlat[:, 0], lonlat[:, 1])
    return np.asarray(x), np.asarray(y)


@pytest.mark.parametrize(
    "crs, pixel, margin, field",
    [
        ("EPSG:32617", 5.0, 50.0, lambda x, y: 500.0 + 0.05 * (x - 560_000.0) - 0.03 * (y - 4_116_000.0)),
        ("EPSG:4326", 5e-5, 5e-4, lambda x, y: 500.0 + 800.0 * (x + 80.578) + 1500.0 * (y - 37.1962)),
    ],
)
def test_geotiff_in_any_crs_round_trips_onto_the_grid(
    tmp_path: Path, crs: str, pixel: float, margin: float, field: Field
) -> None:
    path = tmp_path / "dem.tif"
    _write_geotiff(path, crs, field, pixel, margin)
    terrain = read_dem_file(path, GRID, LocalFrame(ORIGIN), "EGM96")
    expected = field(*_cell_centres_in(crs)).reshape(GRID.shape)
    assert terrain.vertical_datum == "EGM96"
    assert np.abs(terrain.elevation_amsl_m - expected).max() < 0.05  # bilinear of a linear field, float32 data
    # Row 0 of the terrain is the south edge: heights must follow the field's north-south trend.
    assert np.sign(terrain.elevation_amsl_m[-1].mean() - terrain.elevation_amsl_m[0].mean()) == np.sign(
        expected[-1].mean() - expected[0].mean()
    )
    same = read_dem_bytes(path.read_bytes(), GRID, LocalFrame(ORIGIN), "EGM96")
    assert np.array_equal(same.elevation_amsl_m, terrain.elevation_amsl_m)


def _flat(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.full_like(x, 450.0)


def test_all_nodata_dem_is_a_clear_error(tmp_path: Path) -> None:
    path = tmp_path / "void.tif"
    _write_geotiff(path, "EPSG:32617", _flat, 5.0, 50.0, nodata_mask=lambda x, y: np.ones_like(x, dtype=bool))
    with pytest.raises(DemError, match="no valid elevation"):
        read_dem_file(path, GRID, LocalFrame(ORIGIN), "EGM96")


def test_small_voids_are_filled_and_large_gaps_rejected(tmp_path: Path) -> None:
    ex, ny = _cell_centres_in("EPSG:32617")
    x_mid, y_mid = float(np.median(ex)), float(np.median(ny))
    small, large = tmp_path / "small.tif", tmp_path / "large.tif"
    _write_geotiff(small, "EPSG:32617", _flat, 5.0, 50.0, lambda x, y: np.hypot(x - x_mid, y - y_mid) < 15.0)
    _write_geotiff(large, "EPSG:32617", _flat, 5.0, 50.0, lambda x, y: x < x_mid)
    filled = read_dem_file(small, GRID, LocalFrame(ORIGIN), "EGM96")
    assert np.allclose(filled.elevation_amsl_m, 450.0)
    with pytest.raises(DemError, match="without data"):
        read_dem_file(large, GRID, LocalFrame(ORIGIN), "EGM96")


def test_corrupt_bytes_and_config_errors_name_the_source(tmp_path: Path) -> None:
    with pytest.raises(DemError, match="cannot read"):
        read_dem_bytes(b"II*\x00 definitely not a tiff", GRID, LocalFrame(ORIGIN), "EGM96")
    cfg_path = tmp_path / "dem.toml"
    cfg_path.write_text(f'[terrain]\nsource = "geotiff"\ngeotiff_path = "{tmp_path / "missing.tif"}"\n')
    cfg = load_config(DEFAULT_SCENARIO, cfg_path).scenario
    with pytest.raises(ConfigError) as err:
        build_terrain(cfg, LocalFrame(cfg.origin))
    assert err.value.key == "terrain.geotiff_path"
