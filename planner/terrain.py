"""Terrain: elevation samples on the planning grid with bilinear lookup, gradient and slope.

Elevations are metres above mean sea level (AMSL) at cell centres, ``(n_y, n_x)``. Between centres the
surface is bilinear; beyond the outermost centres it is continued with the edge values (elevation) and the
edge gradient (gradient), so callers may query anywhere.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from planner.errors import require
from planner.grid import GridSpec

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class BilinearStencil:
    """Flat indices of the four surrounding samples and their weights, each ``(m,)``."""

    i00: NDArray[np.int64]
    i10: NDArray[np.int64]
    i01: NDArray[np.int64]
    i11: NDArray[np.int64]
    w00: FloatArray
    w10: FloatArray
    w01: FloatArray
    w11: FloatArray

    def apply(self, values_flat: FloatArray) -> FloatArray:
        """Interpolate a flat ``(n_cells,)`` or ``(n_cells, k)`` array at the stencil's points."""
        v = values_flat
        if v.ndim == 1:
            return self.w00 * v[self.i00] + self.w10 * v[self.i10] + self.w01 * v[self.i01] + self.w11 * v[self.i11]
        return (
            self.w00[:, None] * v[self.i00]
            + self.w10[:, None] * v[self.i10]
            + self.w01[:, None] * v[self.i01]
            + self.w11[:, None] * v[self.i11]
        )


@dataclass(frozen=True, slots=True)
class Terrain:
    """Elevation model on a :class:`GridSpec`.

    Attributes
    ----------
    grid: the planning grid.
    elevation_amsl_m: ``(n_y, n_x)`` heights at cell centres, metres AMSL.
    vertical_datum: name of the height reference of the source (e.g. ``"EGM96"``); informative only.
    gradient_flat: ``(n_cells, 2)`` central-difference gradient (dz/dx, dz/dy) at cell centres, m/m.
    """

    grid: GridSpec
    elevation_amsl_m: FloatArray
    vertical_datum: str = "unknown"
    gradient_flat: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        elev = np.asarray(self.elevation_amsl_m, dtype=np.float64)
        require(
            elev.shape == self.grid.shape,
            "terrain.elevation_amsl_m",
            f"shape must be (n_y, n_x) = {self.grid.shape}, got {elev.shape}",
        )
        require(bool(np.all(np.isfinite(elev))), "terrain.elevation_amsl_m", "contains NaN or inf (nodata?)")
        elev.setflags(write=False)
        object.__setattr__(self, "elevation_amsl_m", elev)
        d_dy, d_dx = np.gradient(elev, self.grid.resolution_m)
        grad = np.stack([d_dx.ravel(), d_dy.ravel()], axis=1)
        grad.setflags(write=False)
        object.__setattr__(self, "gradient_flat", grad)

    def stencil(self, points_enu_m: FloatArray) -> BilinearStencil:
        """Bilinear stencil over cell centres for ``(m, 2)`` points, clamped to the outermost centres."""
        g = self.grid
        p = np.atleast_2d(points_enu_m)
        fx = np.clip((p[:, 0] - g.x0_m) / g.resolution_m - 0.5, 0.0, g.n_x - 1.0)
        fy = np.clip((p[:, 1] - g.y0_m) / g.resolution_m - 0.5, 0.0, g.n_y - 1.0)
        ix = np.minimum(fx.astype(np.int64), g.n_x - 2)
        iy = np.minimum(fy.astype(np.int64), g.n_y - 2)
        tx, ty = fx - ix, fy - iy
        i00 = iy * g.n_x + ix
        return BilinearStencil(
            i00=i00,
            i10=i00 + 1,
            i01=i00 + g.n_x,
            i11=i00 + g.n_x + 1,
            w00=(1 - tx) * (1 - ty),
            w10=tx * (1 - ty),
            w01=(1 - tx) * ty,
            w11=tx * ty,
        )

    def elevation_at(self, points_enu_m: FloatArray) -> FloatArray:
        """Bilinear elevation (m AMSL) at ``(m, 2)`` points; ``(m,)``."""
        return self.stencil(points_enu_m).apply(self.elevation_amsl_m.ravel())

    def gradient_at(self, points_enu_m: FloatArray) -> FloatArray:
        """Interpolated terrain gradient ``(dz/dx, dz/dy)`` (m/m, pointing uphill) at ``(m, 2)`` points."""
        return self.stencil(points_enu_m).apply(self.gradient_flat)

    def slope_deg_at(self, points_enu_m: FloatArray) -> FloatArray:
        """Terrain slope angle in degrees at ``(m, 2)`` points."""
        return np.degrees(np.arctan(np.linalg.norm(self.gradient_at(points_enu_m), axis=1)))

    def slope_deg_grid(self) -> FloatArray:
        """``(n_y, n_x)`` slope angle at cell centres, degrees."""
        norm = np.linalg.norm(self.gradient_flat, axis=1).reshape(self.grid.shape)
        return np.degrees(np.arctan(norm))
