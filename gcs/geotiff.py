"""Writing grids as GeoTIFF (``heatmap.tif``, ``terrain.tif``) in the incident's local frame."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rasterio
from numpy.typing import NDArray
from rasterio.transform import from_origin

from gcs.geodetic import LocalFrame
from planner.grid import GridSpec


def write_grid_geotiff(
    path: Path, grid: GridSpec, frame: LocalFrame, values: NDArray[np.float64], description: str
) -> None:
    """One float32 band, north-up (the grid's row 0 is its southern edge, so rows are flipped), written
    to a temporary name and renamed so a reader never sees half a file."""
    x_min, _, _, y_max = grid.extent_m
    tmp = path.with_suffix(path.suffix + ".tmp")
    with rasterio.open(
        tmp,
        "w",
        driver="GTiff",
        width=grid.n_x,
        height=grid.n_y,
        count=1,
        dtype="float32",
        crs=frame.crs.to_wkt(),
        transform=from_origin(x_min, y_max, grid.resolution_m, grid.resolution_m),
        compress="deflate",
    ) as ds:
        ds.write(np.asarray(values, dtype=np.float32)[::-1], 1)
        ds.set_band_description(1, description)
    tmp.replace(path)
