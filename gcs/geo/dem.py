"""Reading real DEMs (GeoTIFF, any CRS) onto the planning grid through rasterio.

The DEM is reprojected with bilinear resampling straight onto the grid's cells in the incident's local
frame (rasterio/GDAL warp). Nodata pixels stay nodata through the warp; cells that end up without data
are filled from the nearest valid cells when they are a small share of the grid (edges, voids), and are
an error when the DEM does not cover enough of the area (``max_fill_fraction``) or holds no data at all.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rasterio
from numpy.typing import NDArray
from rasterio.errors import RasterioIOError
from rasterio.io import MemoryFile
from rasterio.warp import Resampling, reproject, transform_bounds

from gcs.errors import DemError
from gcs.geo.geodetic import LocalFrame
from gcs.geo.geotiff import north_up_transform, write_grid_geotiff
from planner.grid import GridSpec
from planner.terrain import Terrain

FloatArray = NDArray[np.float64]


def read_dem_file(
    path: Path | str, grid: GridSpec, frame: LocalFrame, vertical_datum: str, max_fill_fraction: float = 0.05
) -> Terrain:
    """Resample the GeoTIFF at ``path`` onto ``grid``; see the module docstring for nodata handling."""
    try:
        with rasterio.open(path) as ds:
            return _resample(ds, grid, frame, vertical_datum, max_fill_fraction, str(path))
    except RasterioIOError as err:
        raise DemError(f"cannot read DEM {str(path)!r}: {err}") from None


def read_dem_bytes(
    data: bytes, grid: GridSpec, frame: LocalFrame, vertical_datum: str, max_fill_fraction: float = 0.05
) -> Terrain:
    """As :func:`read_dem_file`, from GeoTIFF bytes (e.g. a network payload)."""
    try:
        with MemoryFile(data) as mem, mem.open() as ds:
            return _resample(ds, grid, frame, vertical_datum, max_fill_fraction, "<bytes>")
    except RasterioIOError as err:
        raise DemError(f"cannot read DEM bytes: {err}") from None


def _resample(
    ds: rasterio.io.DatasetReader,
    grid: GridSpec,
    frame: LocalFrame,
    vertical_datum: str,
    max_fill_fraction: float,
    name: str,
) -> Terrain:
    if ds.crs is None:
        raise DemError(f"DEM {name} has no coordinate reference system")
    north_up = warp_to_grid(ds, grid, frame)
    elevation = _fill_nodata(north_up[::-1].copy(), max_fill_fraction, name)
    return Terrain(grid, elevation, vertical_datum=vertical_datum)


def warp_to_grid(ds: rasterio.io.DatasetReader, grid: GridSpec, frame: LocalFrame) -> FloatArray:
    """Bilinear warp of band 1 onto ``grid``, north-up rows (GeoTIFF order); NaN where no data."""
    destination = np.full((grid.n_y, grid.n_x), np.nan, dtype=np.float64)
    _, x_max, _, y_max = grid.extent_m
    transform = north_up_transform(grid.x0_m, y_max, grid.resolution_m)
    reproject(
        source=rasterio.band(ds, 1),
        destination=destination,
        src_nodata=ds.nodata,
        dst_transform=transform,
        dst_crs=frame.crs.to_wkt(),
        dst_nodata=np.nan,
        resampling=Resampling.bilinear,
    )
    return destination


def _fill_nodata(elevation: FloatArray, max_fill_fraction: float, name: str) -> FloatArray:
    missing = ~np.isfinite(elevation)
    share = float(missing.mean())
    if share == 1.0:
        raise DemError(f"DEM {name} holds no valid elevation over the search area (all nodata or no overlap)")
    if share > max_fill_fraction:
        raise DemError(
            f"DEM {name} leaves {share:.1%} of the search area without data "
            f"(more than the {max_fill_fraction:.1%} that may be filled)"
        )
    if share > 0:
        from scipy.ndimage import distance_transform_edt  # only real DEMs with voids need it

        _, (iy, ix) = distance_transform_edt(missing, return_indices=True)
        elevation = elevation[iy, ix]
    return elevation


def read_dem_native(
    path: Path | str, frame: LocalFrame, vertical_datum: str, max_fill_fraction: float = 0.02
) -> Terrain:
    """Read a GeoTIFF onto a grid of its own extent in ``frame``: the whole raster when it is already in the
    frame's projection (values kept exactly), else the largest frame-aligned box inside it (one pixel in)."""
    try:
        with rasterio.open(path) as ds:
            if ds.crs is None:
                raise DemError(f"DEM {str(path)!r} has no coordinate reference system")
            grid = _native_grid(ds, frame, str(path))
            return _resample(ds, grid, frame, vertical_datum, max_fill_fraction, str(path))
    except RasterioIOError as err:
        raise DemError(f"cannot read DEM {str(path)!r}: {err}") from None


def _native_grid(ds: rasterio.io.DatasetReader, frame: LocalFrame, name: str) -> GridSpec:
    dst = frame.crs.to_wkt()
    x0, y0, x1, y1 = transform_bounds(ds.crs, dst, *ds.bounds, densify_pts=21)
    resolution = min((x1 - x0) / ds.width, (y1 - y0) / ds.height)
    same = rasterio.crs.CRS.from_wkt(dst) == ds.crs
    if not same:  # reprojected: the outer box has corners without data; keep one pixel inside
        x0, y0, x1, y1 = x0 + resolution, y0 + resolution, x1 - resolution, y1 - resolution
    n_x, n_y = int(round((x1 - x0) / resolution)), int(round((y1 - y0) / resolution))
    if n_x < 2 or n_y < 2:
        raise DemError(f"DEM {name} is too small ({ds.width} x {ds.height} pixels) to plan on")
    return GridSpec(float(x0), float(y0), float(resolution), n_x, n_y)


def write_terrain_geotiff(path: Path | str, terrain: Terrain, frame: LocalFrame) -> None:
    """Write ``terrain`` as a float32 GeoTIFF in ``frame``'s projection, metres AMSL, north-up."""
    tags = {"vertical_datum": terrain.vertical_datum, "units": "m AMSL"}
    write_grid_geotiff(path, terrain.grid, frame, terrain.elevation_amsl_m, "elevation m AMSL", tags)
