"""DEM tiles arriving as GeoTIFF bytes: validation at ingest, and the mosaic onto an incident's grid.

At ingest a tile is opened from memory (rasterio ``MemoryFile``, no temporary file), checked (TIFF magic,
georeferenced, a CRS, a size within the limit, every pixel readable, plausible heights) and summarised
(:class:`TileInput`: footprint in WGS84, share of valid pixels, vertical datum). The bytes themselves are
stored unchanged.

The mosaic warps each tile that overlaps the grid onto it (bilinear, nodata preserved; see
:func:`gcs.geo.dem.warp_to_grid`) in ``tile_id`` order; a cell takes the first tile with data there. Cells no tile
covers are filled from their nearest neighbours when they are at most ``max_fill_fraction`` of the grid, and
are an error otherwise.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import rasterio
from numpy.typing import NDArray
from pyproj import CRS
from rasterio.errors import NotGeoreferencedWarning, RasterioError
from rasterio.io import MemoryFile
from rasterio.warp import transform as warp_transform
from rasterio.warp import transform_bounds
from scipy.ndimage import distance_transform_edt

from gcs.geo.dem import warp_to_grid
from gcs.geo.geodetic import LocalFrame
from gcs.service.protocol import Code, ServiceError
from planner.grid import GridSpec
from planner.terrain import Terrain

FloatArray = NDArray[np.float64]
TIFF_MAGIC = (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+")
# Heights outside this range are taken for an undeclared nodata value (e.g. -32768 or -9999).
PLAUSIBLE_ELEVATION_M = (-500.0, 9000.0)


@dataclass(frozen=True, slots=True)
class TileInput:
    """Summary of one accepted tile.

    footprint_lonlat: the four corners ``[lon, lat]`` (NW, NE, SE, SW); bounds_lonlat: ``(w, s, e, n)``.
    valid_fraction: share of the tile's pixels holding data.
    """

    tile_id: str
    crs: str
    width: int
    height: int
    resolution: tuple[float, float]
    bounds_lonlat: tuple[float, float, float, float]
    footprint_lonlat: tuple[tuple[float, float], ...]
    valid_fraction: float
    vertical_datum: str
    size_bytes: int

    def overlaps(self, bounds_lonlat: tuple[float, float, float, float]) -> bool:
        w, s, e, n = self.bounds_lonlat
        w2, s2, e2, n2 = bounds_lonlat
        return w <= e2 and w2 <= e and s <= n2 and s2 <= n


def _invalid(message: str) -> ServiceError:
    return ServiceError(Code.INVALID_DEM, message)


def parse_tile(tile_id: str, data: bytes, max_pixels: int, default_datum: str) -> TileInput:
    """Validate GeoTIFF ``data`` and summarise it; :class:`ServiceError` (``invalid_dem``) otherwise."""
    if data[:4] not in TIFF_MAGIC:
        raise _invalid(f"tile {tile_id!r} is not a GeoTIFF (first bytes {data[:4]!r}, expected a TIFF header)")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", NotGeoreferencedWarning)
            with MemoryFile(data) as mem, mem.open() as ds:
                return _summarise(tile_id, ds, max_pixels, default_datum, len(data))
    except NotGeoreferencedWarning:
        raise _invalid(f"tile {tile_id!r} is not georeferenced (no geotransform)") from None
    except (RasterioError, ValueError) as err:
        raise _invalid(f"tile {tile_id!r} cannot be read (corrupt or truncated GeoTIFF?): {err}") from None


def _summarise(tile_id: str, ds: rasterio.io.DatasetReader, max_pixels: int, datum: str, size: int) -> TileInput:
    if ds.driver != "GTiff":
        raise _invalid(f"tile {tile_id!r} is {ds.driver}, expected GTiff")
    if ds.crs is None:
        raise _invalid(f"tile {tile_id!r} has no coordinate reference system")
    if ds.width * ds.height > max_pixels:
        raise ServiceError(
            Code.PAYLOAD_TOO_LARGE, f"tile {tile_id!r} has {ds.width} x {ds.height} pixels, more than {max_pixels}"
        )
    band = ds.read(1, masked=True)
    values = np.ma.masked_invalid(band.astype(np.float64))
    valid = ~np.ma.getmaskarray(values)
    if not valid.any():
        raise _invalid(f"tile {tile_id!r} holds no valid elevation (all nodata)")
    lo, hi = float(values.min()), float(values.max())
    if lo < PLAUSIBLE_ELEVATION_M[0] or hi > PLAUSIBLE_ELEVATION_M[1]:
        raise _invalid(
            f"tile {tile_id!r} has heights {lo:g}..{hi:g} m, outside {PLAUSIBLE_ELEVATION_M} m "
            f"(undeclared nodata value? declared nodata: {ds.nodata})"
        )
    left, bottom, right, top = ds.bounds
    bounds = transform_bounds(ds.crs, "EPSG:4326", left, bottom, right, top, densify_pts=21)
    xs, ys = warp_transform(ds.crs, "EPSG:4326", [left, right, right, left], [top, top, bottom, bottom])
    return TileInput(
        tile_id=tile_id,
        crs=ds.crs.to_string(),
        width=ds.width,
        height=ds.height,
        resolution=(float(ds.res[0]), float(ds.res[1])),
        bounds_lonlat=tuple(float(b) for b in bounds),  # type: ignore[arg-type]
        footprint_lonlat=tuple((float(x), float(y)) for x, y in zip(xs, ys, strict=True)),
        valid_fraction=float(valid.mean()),
        vertical_datum=_vertical_datum(ds.crs, datum),
        size_bytes=size,
    )


def _vertical_datum(crs: rasterio.crs.CRS, default: str) -> str:
    """The vertical part of a compound CRS (e.g. ``EGM96 height``), else ``default``."""
    parsed = CRS.from_wkt(crs.to_wkt())
    if parsed.is_compound and len(parsed.sub_crs_list) > 1:
        return str(parsed.sub_crs_list[1].name)
    return default


@dataclass(frozen=True, slots=True)
class Mosaic:
    """Terrain on the grid, and how much of the grid each tile (and all of them) covered before filling."""

    terrain: Terrain
    coverage_fraction: float
    tile_coverage: dict[str, float]


def mosaic_tiles(
    tiles: Sequence[TileInput],
    read_bytes: Callable[[str], bytes | None],
    grid: GridSpec,
    frame: LocalFrame,
    max_fill_fraction: float,
) -> Mosaic:
    """Warp ``tiles`` (bytes fetched with ``read_bytes(tile_id)``) onto ``grid``; see the module docstring."""
    datums = sorted({t.vertical_datum for t in tiles})
    if len(datums) > 1:
        raise ServiceError(Code.INVALID_DEM, f"tiles mix vertical datums {datums}; one plan must use one datum")
    north_up = np.full(grid.shape, np.nan)
    coverage: dict[str, float] = {}
    for tile in sorted(tiles, key=lambda t: t.tile_id):
        data = read_bytes(tile.tile_id)
        if data is None:
            continue
        with MemoryFile(data) as mem, mem.open() as ds:
            warped = warp_to_grid(ds, grid, frame)
        has = np.isfinite(warped)
        coverage[tile.tile_id] = float(has.mean())
        fill = has & ~np.isfinite(north_up)
        north_up[fill] = warped[fill]
    elevation = north_up[::-1].copy()
    missing = ~np.isfinite(elevation)
    covered = 1.0 - float(missing.mean())
    if covered == 0.0:
        raise ServiceError(Code.OUTSIDE_TERRAIN, "no DEM tile covers the incident's planning area")
    if 1.0 - covered > max_fill_fraction:
        raise ServiceError(
            Code.OUTSIDE_TERRAIN,
            f"the DEM tiles cover {covered:.1%} of the planning area; at most {max_fill_fraction:.1%} may be "
            "filled (put the missing tiles)",
        )
    if missing.any():
        _, (iy, ix) = distance_transform_edt(missing, return_indices=True)
        elevation = elevation[iy, ix]
    terrain = Terrain(grid, elevation, vertical_datum=datums[0] if datums else "unknown")
    return Mosaic(terrain, covered, coverage)
