"""DEM tiles as GeoTIFF bytes: validation at ingest and the mosaic of several tiles in different CRSs."""

from __future__ import annotations

import numpy as np
import pytest
from rasterio.transform import from_origin

from gcs.geo.geodetic import LocalFrame
from gcs.service.protocol import Code, ServiceError
from gcs.service.tiles import mosaic_tiles, parse_tile
from planner.grid import GridSpec
from planner.scenario import GeoOrigin
from tests.gcs.service.helpers import LAT0, LON0, geotiff, plane_m, utm_of, utm_tile

X0, Y0 = utm_of(LON0, LAT0)


def test_a_utm_tile_is_summarised_in_wgs84() -> None:
    data = utm_tile(X0, Y0 + 640.0)
    t = parse_tile("t1", data, 10**6, "EGM96")
    assert (t.width, t.height, t.resolution) == (64, 64, (10.0, 10.0))
    assert t.crs == "EPSG:32632" and t.vertical_datum == "EGM96" and t.valid_fraction == 1.0
    w, s, e, n = t.bounds_lonlat
    assert w < LON0 < e and s == pytest.approx(LAT0, abs=1e-4) and n > s
    assert len(t.footprint_lonlat) == 4 and t.size_bytes == len(data)


def test_nodata_lowers_the_valid_fraction() -> None:
    holes = np.zeros((64, 64), dtype=bool)
    holes[:16] = True
    t = parse_tile("t", utm_tile(X0, Y0 + 640, nodata=-9999.0, holes=holes), 10**6, "EGM96")
    assert t.valid_fraction == pytest.approx(0.75)


def test_a_compound_crs_names_its_vertical_datum() -> None:
    data = geotiff("EPSG:4326+5773", from_origin(LON0, LAT0 + 0.01, 0.0001, 0.0001), 32, 32)
    assert "EGM96" in parse_tile("t", data, 10**6, "unknown").vertical_datum


@pytest.mark.parametrize(
    ("make", "code", "words"),
    [
        (lambda: b"\x89PNG\r\n\x1a\n" + bytes(100), Code.INVALID_DEM, "not a GeoTIFF"),
        (lambda: utm_tile(X0, Y0)[:600], Code.INVALID_DEM, "cannot be read"),
        (lambda: utm_tile(X0, Y0)[:-2000], Code.INVALID_DEM, "cannot be read"),
        (lambda: b"II*\x00" + bytes(range(256)) * 8, Code.INVALID_DEM, "cannot be read"),
        (
            lambda: geotiff("EPSG:4326", from_origin(8, 47, 0.001, 0.001), 8, 8, surface=lambda x, y: x * 0 - 32768.0),
            Code.INVALID_DEM,
            "undeclared nodata",
        ),
        (
            lambda: utm_tile(X0, Y0, nodata=-9999.0, holes=np.ones((64, 64), dtype=bool)),
            Code.INVALID_DEM,
            "no valid elevation",
        ),
        (lambda: utm_tile(X0, Y0, size_px=128), Code.PAYLOAD_TOO_LARGE, "pixels"),
    ],
)
def test_bad_tiles_are_refused(make, code: str, words: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ServiceError) as info:
        parse_tile("bad", make(), 100 * 100, "EGM96")
    assert info.value.code == code and words in info.value.message


def test_an_ungeoreferenced_tiff_is_refused() -> None:
    import warnings

    from rasterio.errors import NotGeoreferencedWarning
    from rasterio.io import MemoryFile

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotGeoreferencedWarning)
        with MemoryFile() as mem:
            with mem.open(driver="GTiff", width=8, height=8, count=1, dtype="float32") as ds:
                ds.write(np.full((8, 8), 500.0, dtype=np.float32), 1)
            data = bytes(mem.read())
    with pytest.raises(ServiceError) as info:
        parse_tile("plain", data, 10**6, "EGM96")
    assert info.value.code == Code.INVALID_DEM


def test_two_tiles_in_different_crs_mosaic_onto_the_grid() -> None:
    """West half in UTM, east half in WGS84 degrees: together they cover the grid and reproduce the surface."""
    frame = LocalFrame(GeoOrigin(LAT0, LON0))
    grid = GridSpec(0.0, 0.0, 10.0, 40, 30)
    west = utm_tile(X0 - 100.0, Y0 + 400.0, size_px=46)  # about x -100..360 m, y -60..400 m
    east_lon = float(frame.to_wgs84_deg(np.array([[150.0, 0.0]]))[0, 0])  # from x = 150 m eastwards
    east = geotiff("EPSG:4326", from_origin(east_lon, LAT0 + 0.004, 0.00005, 0.00005), 80, 100)
    tiles = {"west": west, "east": east}
    infos = [parse_tile(k, v, 10**6, "EGM96") for k, v in tiles.items()]
    mosaic = mosaic_tiles(infos, tiles.get, grid, frame, max_fill_fraction=0.0)
    assert mosaic.coverage_fraction == 1.0
    # the first tile (by id) wins where both have data; each tile's coverage counts all cells it has data for
    assert 0.85 < mosaic.tile_coverage["west"] < 0.95 and 0.55 < mosaic.tile_coverage["east"] < 0.7
    lonlat = frame.to_wgs84_deg(grid.cell_centres_enu_m())
    expected = plane_m(lonlat[:, 0], lonlat[:, 1]).reshape(grid.shape)
    assert np.abs(mosaic.terrain.elevation_amsl_m - expected).max() < 0.5  # bilinear on a plane: near exact


def test_small_gaps_are_filled_and_large_ones_refused() -> None:
    frame = LocalFrame(GeoOrigin(LAT0, LON0))
    grid = GridSpec(0.0, 0.0, 10.0, 20, 20)
    tile = utm_tile(X0 - 50.0, Y0 + 150.0, size_px=40)  # about [-50, 350] x [-250, 150]: the top 50 m missing
    info = parse_tile("t", tile, 10**6, "EGM96")
    with pytest.raises(ServiceError) as info_err:
        mosaic_tiles([info], {"t": tile}.get, grid, frame, max_fill_fraction=0.2)
    assert info_err.value.code == Code.OUTSIDE_TERRAIN and "cover 75.0%" in info_err.value.message
    filled = mosaic_tiles([info], {"t": tile}.get, grid, frame, max_fill_fraction=0.3)
    assert filled.coverage_fraction == pytest.approx(0.75)
    assert np.all(np.isfinite(filled.terrain.elevation_amsl_m))


def test_mixed_vertical_datums_are_refused() -> None:
    frame = LocalFrame(GeoOrigin(LAT0, LON0))
    a = parse_tile("a", utm_tile(X0, Y0 + 640), 10**6, "EGM96")
    b = parse_tile("b", utm_tile(X0, Y0 + 640), 10**6, "EGM2008")
    with pytest.raises(ServiceError) as info:
        mosaic_tiles([a, b], lambda _: None, GridSpec(0, 0, 10, 4, 4), frame, 0.0)
    assert "mix vertical datums" in info.value.message
