"""Writing grids as GeoTIFF (``heatmap.tif``, ``terrain.tif``) in the incident's local frame."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rasterio
from affine import Affine
from numpy.typing import NDArray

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
    _, _, _, y_max = grid.extent_m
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
        transform=north_up_transform(grid.x0_m, y_max, grid.resolution_m),
        nodata=np.nan,
        compress="deflate",
    ) as ds:
        ds.write(np.asarray(values, dtype=np.float32)[::-1], 1)
        ds.set_band_description(1, description)
        if tags:
            ds.update_tags(**tags)
    tmp.replace(path)
