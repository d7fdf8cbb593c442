"""Writing grids as GeoTIFF (``heatmap.tif``, ``terrain.tif``, the daemon's ``belief``) in the incident's local
frame."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import rasterio
from affine import Affine
from numpy.typing import NDArray
from rasterio.io import MemoryFile

from gcs.geo.geodetic import LocalFrame
from planner.grid import GridSpec


def north_up_transform(west_m: float, north_m: float, resolution_m: float) -> Affine:
    """Pixel -> frame transform of a north-up raster (built directly: ``from_origin`` warns under affine 3.1)."""
    return Affine(resolution_m, 0.0, west_m, 0.0, -resolution_m, north_m)


def write_grid_geotiff(
    path: Path | str,
    grid: GridSpec,
    frame: LocalFrame,
    values: NDArray[np.float64],
    description: str,
    tags: dict[str, str] | None = None,
) -> None:
    """One float32 band, north-up (the grid's row 0 is its southern edge, so rows are flipped), written
    to a temporary name and renamed so a reader never sees half a file."""
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")
    with rasterio.open(tmp, "w", **_profile(grid, frame, "float32")) as ds:
        _fill(ds, values, "float32", description, tags)
    tmp.replace(path)


def grid_geotiff_bytes(
    grid: GridSpec,
    frame: LocalFrame,
    values: NDArray[np.float64],
    description: str,
    tags: dict[str, str] | None = None,
    dtype: str = "float64",
) -> bytes:
    """:func:`write_grid_geotiff`'s file as bytes (in memory), ``dtype`` per pixel (float64 keeps a
    probability grid summing to 1 to the last digit)."""
    with MemoryFile() as mem:
        with mem.open(**_profile(grid, frame, dtype)) as ds:
            _fill(ds, values, dtype, description, tags)
        return bytes(mem.read())


def _profile(grid: GridSpec, frame: LocalFrame, dtype: str) -> dict[str, Any]:
    _, _, _, y_max = grid.extent_m
    return {
        "driver": "GTiff",
        "width": grid.n_x,
        "height": grid.n_y,
        "count": 1,
        "dtype": dtype,
        "crs": frame.crs.to_wkt(),
        "transform": north_up_transform(grid.x0_m, y_max, grid.resolution_m),
        "nodata": np.nan,
        "compress": "deflate",
    }


def _fill(ds: Any, values: NDArray[np.float64], dtype: str, description: str, tags: dict[str, str] | None) -> None:
    ds.write(np.asarray(values, dtype=dtype)[::-1], 1)
    ds.set_band_description(1, description)
    if tags:
        ds.update_tags(**tags)
