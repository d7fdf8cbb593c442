"""The page's image overlays: the DEM as a hillshade and a belief as a heatmap, rendered to PNG with matplotlib.

The planning grid lives in the incident's transverse Mercator frame; a map overlay is a lon/lat rectangle. So
each image is resampled (nearest cell) onto a regular lon/lat raster covering the grid, pixels outside the grid
transparent, and served with its bounds ``[[south, west], [north, east]]``. Rendering runs in a worker thread
and is cached by a revision key (:class:`RenderCache`), so the daemon's event loop never renders.
"""

from __future__ import annotations

import asyncio
import io
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

import matplotlib
import matplotlib.image
import numpy as np
from matplotlib.colors import LightSource
from numpy.typing import NDArray

from gcs.geo.frames import frame_at
from gcs.geo.geodetic import LocalFrame
from gcs.web.sources import BeliefGrid
from planner.grid import GridSpec
from planner.terrain import Terrain

MAX_IMAGE_PX = 1024  # longest side of an overlay
MAX_UPSAMPLE = 16  # pixels per grid cell at most
Bounds = list[list[float]]  # [[south, west], [north, east]] degrees


@dataclass(frozen=True, slots=True)
class Overlay:
    """A rendered overlay: PNG bytes, its lon/lat bounds, and numbers for the legend."""

    png: bytes
    bounds: Bounds
    legend: dict[str, float | str]


def lonlat_raster(
    values: NDArray[np.float64], grid: GridSpec, frame: LocalFrame, upsample: float = MAX_UPSAMPLE
) -> tuple[NDArray[np.float64], Bounds]:
    """``values`` (``(n_y, n_x)``, row 0 south) on a regular lon/lat raster (row 0 north), NaN off the grid; at
    most ``upsample`` pixels per cell and :data:`MAX_IMAGE_PX` on the longest side."""
    x0, x1, y0, y1 = grid.extent_m
    corners = frame.to_wgs84_deg([[x0, y0], [x1, y0], [x0, y1], [x1, y1]])
    west, south = corners.min(axis=0)
    east, north = corners.max(axis=0)
    scale = min(MAX_IMAGE_PX / max(grid.n_x, grid.n_y), upsample)
    width, height = (max(2, int(round(n * scale))) for n in (grid.n_x, grid.n_y))
    lon = west + (np.arange(width) + 0.5) * (east - west) / width
    lat = north - (np.arange(height) + 0.5) * (north - south) / height
    lon_grid, lat_grid = np.meshgrid(lon, lat)
    xy = frame.to_enu_m(lon_grid.ravel(), lat_grid.ravel())
    index = grid.flat_index(xy)
    flat = np.asarray(values, dtype=np.float64).ravel()
    out = np.where(index >= 0, flat[np.maximum(index, 0)], np.nan).reshape(height, width)
    return out, [[float(south), float(west)], [float(north), float(east)]]


def _png(rgba: NDArray[np.float64]) -> bytes:
    buf = io.BytesIO()
    matplotlib.image.imsave(buf, np.clip(rgba, 0.0, 1.0), format="png")
    return buf.getvalue()


def hillshade_overlay(terrain: Terrain, origin_frame: LocalFrame) -> Overlay:
    """The DEM shaded from the north-west (315 deg, 45 deg up), mostly grey with a faint tint of its heights, so
    the belief and the paths drawn over it stay readable."""
    z = terrain.elevation_amsl_m
    res = terrain.grid.resolution_m
    lo, hi = float(np.nanmin(z)), float(np.nanmax(z))
    light = LightSource(azdeg=315, altdeg=45)
    shade = light.hillshade(z[::-1], vert_exag=2.0, dx=res, dy=res)[::-1]  # the light wants row 0 north
    tint = matplotlib.colormaps["gist_earth"](0.35 + 0.5 * (z - lo) / max(hi - lo, 1e-9))[:, :, :3]
    rgb = 0.3 * tint + 0.7 * (0.25 + 0.75 * shade)[:, :, None]
    # one pixel per cell (at most): the browser's smoothing suits a shaded relief
    channels = [lonlat_raster(rgb[:, :, c], terrain.grid, origin_frame, 1.0) for c in range(3)]
    bounds = channels[0][1]
    stack = np.stack([c[0] for c in channels], axis=-1)
    alpha = np.where(np.isnan(stack[:, :, 0]), 0.0, 1.0)
    rgba = np.dstack([np.nan_to_num(stack), alpha])
    return Overlay(_png(rgba), bounds, {"min_amsl_m": round(lo, 1), "max_amsl_m": round(hi, 1)})


def belief_overlay(belief: BeliefGrid) -> Overlay:
    """Probability per cell as a heat ramp; transparent where it is zero, more opaque where it is high."""
    p = belief.probability
    peak = float(p.max()) if p.size else 0.0
    # crisp cells (upsampled by nearest cell): the belief is a per-cell quantity
    image, bounds = lonlat_raster(p / peak if peak > 0 else p, belief.grid, frame_at(belief.origin))
    level = np.sqrt(np.clip(np.nan_to_num(image), 0.0, 1.0))  # square root: the tail stays visible
    rgba = matplotlib.colormaps["inferno"](level)
    rgba[:, :, 3] = np.where(np.isnan(image) | (level < 0.03), 0.0, 0.35 + 0.6 * level)
    legend: dict[str, float | str] = {
        "peak_per_cell": peak,
        "cell_m": belief.grid.resolution_m,
        "outside_mass": belief.outside_mass,
        "source": belief.source,
    }
    return Overlay(_png(rgba), bounds, legend)


class RenderCache:
    """Overlays by key, rendered once in a worker thread (concurrent requests for one key share the render)."""

    def __init__(self, keep: int = 8) -> None:
        self.keep = keep
        self._done: OrderedDict[tuple[str, ...], Overlay | None] = OrderedDict()
        self._running: dict[tuple[str, ...], asyncio.Future[Overlay | None]] = {}

    async def get(self, key: tuple[str, ...], render: Callable[[], Overlay | None]) -> Overlay | None:
        if key in self._done:
            self._done.move_to_end(key)
            return self._done[key]
        running = self._running.get(key)
        if running is None:
            running = asyncio.ensure_future(asyncio.to_thread(render))
            self._running[key] = running
            try:
                result = await running
            finally:
                self._running.pop(key, None)
            self._done[key] = result
            while len(self._done) > self.keep:
                self._done.popitem(last=False)
            return result
        return await asyncio.shield(running)
