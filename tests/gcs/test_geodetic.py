"""Local frame round trips, degE7 integers and vertical datum handling (incl. the missing-geoid-grid case)."""

from __future__ import annotations

import os
import struct
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pyproj
import pytest
from pyproj import Geod

from gcs.geo import geodetic
from gcs.geo.geodetic import (
    LocalFrame,
    VerticalDatumError,
    canonical_datum,
    deg_to_e7,
    e7_to_deg,
    vertical_shift,
)
from planner.scenario import GeoOrigin

ORIGIN = GeoOrigin(47.3769, 8.5417)
GEOD = Geod(ellps="WGS84")


def _metres_between(lon_a, lat_a, lon_b, lat_b) -> np.ndarray:
    _, _, dist = GEOD.inv(np.atleast_1d(lon_a), np.atleast_1d(lat_a), np.atleast_1d(lon_b), np.atleast_1d(lat_b))
    return np.asarray(dist)


@pytest.mark.parametrize(
    "lon, lat",
    [
        (8.5417, 47.3769),  # the origin itself
        (8.61, 47.42),  # scalar, ~6 km away
        ([8.50, 8.55, 8.66, 8.70], [47.30, 47.38, 47.45, 47.50]),  # array, up to ~15 km
    ],
)
def test_wgs84_to_enu_and_back_within_1_cm(lon, lat) -> None:
    frame = LocalFrame(ORIGIN)
    enu = frame.to_enu_m(lon, lat)
    back = frame.to_wgs84_deg(enu)
    assert enu.shape == (np.size(lon), 2)
    assert np.all(_metres_between(back[:, 0], back[:, 1], lon, lat) < 0.01)


@pytest.mark.parametrize("points", [[250.0, -40.0], [[0.0, 0.0], [5000.0, 12000.0], [-3000.0, 800.0]]])
def test_enu_to_wgs84_and_back_within_1_cm(points) -> None:
    frame = LocalFrame(ORIGIN)
    lonlat = frame.to_wgs84_deg(points)
    back = frame.to_enu_m(lonlat[:, 0], lonlat[:, 1])
    assert np.max(np.abs(back - np.atleast_2d(points))) < 0.01


def test_fixed_reference_points() -> None:
    frame = LocalFrame(ORIGIN)
    # On the central meridian a transverse Mercator northing (scale 1) is the meridian arc: 2 km due north.
    lon, lat = frame.to_wgs84_deg([0.0, 2000.0])[0]
    assert lon == pytest.approx(8.5417, abs=1e-9)
    assert lat == pytest.approx(47.3948891113929, abs=1e-9)  # pyproj.Geod.fwd(8.5417, 47.3769, 0, 2000)
    # Off the meridian, local distances are true ground distances (scale error < 1e-6 over 10 km).
    east = frame.to_wgs84_deg([[3000.0, 4000.0]])[0]
    assert _metres_between(8.5417, 47.3769, east[0], east[1])[0] == pytest.approx(5000.0, abs=0.01)


def test_deg_e7_round_trip_and_rounding() -> None:
    deg = np.array([47.39774189, -122.0, 0.0, 179.99999994, -89.123456789])
    e7 = deg_to_e7(deg)
    assert e7.dtype == np.int64
    assert np.all(np.abs(e7_to_deg(e7) - deg) <= 0.5e-7 + 1e-12)
    assert int(deg_to_e7(47.3977419)) == 473977419


def test_datum_names_and_aliases() -> None:
    assert canonical_datum("egm96") == canonical_datum("EPSG:5773") == canonical_datum("EPSG:9707") == "EGM96"
    assert canonical_datum("EGM2008") == canonical_datum("EPSG:3855") == "EGM2008"
    assert canonical_datum("WGS84") == canonical_datum("ellipsoidal") == "WGS84_ELLIPSOID"
    assert canonical_datum("synthetic") == canonical_datum("MSL") == "MSL"
    with pytest.raises(VerticalDatumError, match="NAVD88"):
        canonical_datum("NAVD88")


def test_no_shift_needed_is_identity() -> None:
    assert vertical_shift("EGM96", "as_dem").is_identity
    assert vertical_shift("EGM2008", "EGM2008").is_identity
    unspecified = vertical_shift("synthetic", "EGM96")
    assert unspecified.is_identity and "unspecified" in unspecified.note
    assert np.array_equal(unspecified.apply(8.5, 47.4, [500.0, 600.0]), [500.0, 600.0])


def test_ellipsoidal_dem_needs_a_named_vehicle_geoid() -> None:
    with pytest.raises(VerticalDatumError, match="ellipsoidal"):
        vertical_shift("WGS84_ELLIPSOID", "as_dem")


@pytest.fixture
def proj_data_dir() -> Iterator[str]:
    """PROJ's data directory restored after the test; network access off (grids only from disk)."""
    original = pyproj.datadir.get_data_dir()
    network = pyproj.network.is_network_enabled()
    pyproj.network.set_network_enabled(False)
    try:
        yield original
    finally:
        pyproj.datadir.set_data_dir(original)
        pyproj.network.set_network_enabled(network)


def _grid_free_proj_dir(original: str) -> None:
    """Point PROJ at its own (wheel) data directory alone: its database, but no geoid grids."""
    pyproj.datadir.set_data_dir(original.split(os.pathsep)[0])


@pytest.mark.parametrize(
    "dem, vehicle", [("WGS84_ELLIPSOID", "EGM96"), ("WGS84_ELLIPSOID", "EGM2008"), ("EGM2008", "EGM96")]
)
def test_missing_geoid_grid_is_detected_not_ignored(tmp_path: Path, proj_data_dir: str, dem, vehicle) -> None:
    _grid_free_proj_dir(proj_data_dir)
    # The trap this guards against: pyproj itself returns the height unchanged, silently.
    with pytest.warns(UserWarning):
        group = pyproj.transformer.TransformerGroup("EPSG:4979", "EPSG:4326+5773", always_xy=True)
    assert not group.best_available
    assert group.transformers[0].transform(8.5, 47.4, 500.0)[2] == 500.0
    with pytest.raises(VerticalDatumError, match="geoid grid is missing"):
        vertical_shift(dem, vehicle)


def _write_constant_gtx(path: Path, undulation_m: float) -> None:
    """A global GTX geoid grid (45 deg spacing) of one value: enough for PROJ to find and apply it."""
    rows, cols = 5, 9
    header = struct.pack(">4d2i", -90.0, -180.0, 45.0, 45.0, rows, cols)
    path.write_bytes(header + np.full(rows * cols, undulation_m, dtype=">f4").tobytes())


def test_installed_geoid_grid_is_applied(tmp_path: Path, proj_data_dir: str) -> None:
    _grid_free_proj_dir(proj_data_dir)
    _write_constant_gtx(tmp_path / "egm96_15.gtx", 47.0)
    geodetic.use_geoid_grid_dir(str(tmp_path))
    shift = vertical_shift("WGS84_ELLIPSOID", "EGM96")
    assert not shift.is_identity
    out = shift.apply([8.5, 8.6], [47.4, 47.5], [500.0, 1000.0])
    assert out == pytest.approx([453.0, 953.0], abs=1e-6)
    # EGM96 alone does not give EGM2008: that shift is still refused.
    with pytest.raises(VerticalDatumError):
        vertical_shift("WGS84_ELLIPSOID", "EGM2008")


def test_noop_transformation_is_refused_even_if_reported_available(monkeypatch: pytest.MonkeyPatch) -> None:
    class FakeTransformer:
        description = "Transformation from EGM96 height to WGS 84 (ballpark vertical transformation)"
        definition = "proj=noop ellps=GRS80"

    class FakeGroup:
        def __init__(self, *args: object, **kwargs: object) -> None:
            self.best_available = True
            self.transformers = [FakeTransformer()]

    monkeypatch.setattr(geodetic, "TransformerGroup", FakeGroup)
    with pytest.raises(VerticalDatumError, match="no-op"):
        vertical_shift("WGS84_ELLIPSOID", "EGM96")
