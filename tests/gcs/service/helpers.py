"""Test inputs: GeoJSON features around a fixed place, real GeoTIFF bytes in chosen CRSs, incident states."""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

import numpy as np
from pyproj import Transformer
from rasterio.io import MemoryFile
from rasterio.transform import Affine, from_origin

from gcs.config.fleet import VehicleDefaults
from gcs.config.load import load_config
from gcs.service.client import PutItem
from gcs.service.incident import IncidentState
from gcs.service.intake import IntakeRules, TrackDefaults
from gcs.service.registry import parse_record

LON0, LAT0 = 8.54, 47.39  # near Zurich: UTM zone 32N
UTM32 = "EPSG:32632"


def square(lon0: float = LON0, lat0: float = LAT0, size_deg: float = 0.004) -> list[list[float]]:
    ring = [[lon0, lat0], [lon0 + size_deg, lat0], [lon0 + size_deg, lat0 + size_deg], [lon0, lat0 + size_deg]]
    return ring + [ring[0]]


def sector(ring: list[list[float]] | None = None, **props: Any) -> dict[str, Any]:
    ring = ring or square()
    base = {
        "title": "A 12",
        "status": "PREPARED",
        "entry": [ring[0][0] + 0.0005, ring[0][1] + 0.0005],
        "exit": [ring[2][0] - 0.0005, ring[2][1] - 0.0005],
        "searcher_count": 2,
        "searcher_speed_m_s": 1.4,
    }
    base.update(props)
    return {"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [ring]}, "properties": base}


def encode(doc: Any) -> bytes:
    return json.dumps(doc).encode()


def plane_m(lon: np.ndarray, lat: np.ndarray) -> np.ndarray:
    """A smooth analytic surface (metres) used to check the mosaic: 500 m + a tilt."""
    return 500.0 + (lon - LON0) * 20000.0 + (lat - LAT0) * 10000.0


def geotiff(
    crs: str,
    transform: Affine,
    width: int,
    height: int,
    surface: Callable[[np.ndarray, np.ndarray], np.ndarray] = plane_m,
    nodata: float | None = None,
    holes: np.ndarray | None = None,
) -> bytes:
    """A float32 tile sampling ``surface(lon, lat)`` at pixel centres; ``holes`` (bool mask) become nodata."""
    cols, rows = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    xs, ys = transform * (cols, rows)
    lon, lat = Transformer.from_crs(crs, "EPSG:4326", always_xy=True).transform(xs, ys)
    values = surface(np.asarray(lon), np.asarray(lat)).astype(np.float32)
    if holes is not None:
        values[holes] = nodata
    profile: dict[str, Any] = {
        "driver": "GTiff",
        "width": width,
        "height": height,
        "count": 1,
        "dtype": "float32",
        "crs": crs,
        "transform": transform,
    }
    if nodata is not None:
        profile["nodata"] = nodata
    with MemoryFile() as mem:
        with mem.open(**profile) as ds:
            ds.write(values, 1)
        return bytes(mem.read())


def utm_tile(west_m: float, north_m: float, size_px: int = 64, res_m: float = 10.0, **kw: Any) -> bytes:
    return geotiff(UTM32, from_origin(west_m, north_m, res_m, res_m), size_px, size_px, **kw)


def utm_of(lon: float, lat: float) -> tuple[float, float]:
    x, y = Transformer.from_crs("EPSG:4326", UTM32, always_xy=True).transform(lon, lat)
    return float(x), float(y)


RULES = IntakeRules(
    10**7,
    "EGM96",
    3,
    VehicleDefaults(8.0, 1200.0),
    load_config().service.caltopo,
    TrackDefaults(10.0, 0.7, 60.0, 100.0),
)


def state_of(items: list[PutItem], skip: tuple[str, ...] = ()) -> IncidentState:
    """Incident ``t`` holding ``items`` (one revision each), as the daemon's ingest would leave it."""
    state = IncidentState("t")
    for rev, it in enumerate(items, 1):
        if it.kind in skip:
            continue
        state = state.with_input(it.kind, it.item_id, parse_record(it.kind, it.item_id, it.payload, RULES), rev, "now")
    return state
