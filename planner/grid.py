"""The planning grid: a north-up raster of square cells in the local metric frame.

Conventions: local ENU metres, ``x`` east and ``y`` north; arrays indexed ``[iy, ix]`` with ``iy`` growing
northward (row 0 is the southern edge, unlike a GeoTIFF, whose row 0 is the northern edge).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.errors import require

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True, slots=True)
class GridSpec:
    """A regular grid of ``n_y`` x ``n_x`` cells of ``resolution_m`` metres.

    ``x0_m``, ``y0_m`` are the south-west corner of the grid (not a cell centre) in the local frame.
    """

    x0_m: float
    y0_m: float
    resolution_m: float
    n_x: int
    n_y: int

    def __post_init__(self) -> None:
        require(np.isfinite(self.x0_m) and np.isfinite(self.y0_m), "area.origin", "must be finite metres")
        require(
            np.isfinite(self.resolution_m) and self.resolution_m > 0,
            "area.resolution_m",
            f"must be a positive number of metres, got {self.resolution_m!r} m",
        )
        require(self.n_x >= 2 and self.n_y >= 2, "area.size_m", f"needs at least 2x2 cells, got {self.n_x}x{self.n_y}")

    @classmethod
    def from_extent(cls, size_x_m: float, size_y_m: float, resolution_m: float) -> GridSpec:
        """Grid with its south-west corner at the frame origin, covering ``size_x_m`` by ``size_y_m``."""
        require(
            np.isfinite(resolution_m) and resolution_m > 0,
            "area.resolution_m",
            f"must be a positive number of metres, got {resolution_m!r} m",
        )
        require(size_x_m > 0 and size_y_m > 0, "area.size_m", f"must be positive, got [{size_x_m}, {size_y_m}] m")
        n_x = int(round(size_x_m / resolution_m))
        n_y = int(round(size_y_m / resolution_m))
        return cls(0.0, 0.0, float(resolution_m), n_x, n_y)

    @property
    def shape(self) -> tuple[int, int]:
        """``(n_y, n_x)``: the shape of any per-cell array."""
        return (self.n_y, self.n_x)

    @property
    def n_cells(self) -> int:
        return self.n_x * self.n_y

    @property
    def size_x_m(self) -> float:
        return self.n_x * self.resolution_m

    @property
    def size_y_m(self) -> float:
        return self.n_y * self.resolution_m

    @property
    def cell_area_m2(self) -> float:
        return self.resolution_m * self.resolution_m

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` of the grid edges, metres."""
        return (self.x0_m, self.x0_m + self.size_x_m, self.y0_m, self.y0_m + self.size_y_m)

    def x_centres_m(self) -> FloatArray:
        return np.asarray(self.x0_m + (np.arange(self.n_x) + 0.5) * self.resolution_m, dtype=np.float64)

    def y_centres_m(self) -> FloatArray:
        return np.asarray(self.y0_m + (np.arange(self.n_y) + 0.5) * self.resolution_m, dtype=np.float64)

    def cell_centres_enu_m(self) -> FloatArray:
        """``(n_cells, 2)`` cell centres in row-major ``[iy, ix]`` order."""
        xx, yy = np.meshgrid(self.x_centres_m(), self.y_centres_m())
        return np.stack([xx.ravel(), yy.ravel()], axis=1)

    def contains(self, points_enu_m: FloatArray) -> NDArray[np.bool_]:
        """True for points inside the grid edges (edges included)."""
        p = np.atleast_2d(points_enu_m)
        x_min, x_max, y_min, y_max = self.extent_m
        return (p[:, 0] >= x_min) & (p[:, 0] <= x_max) & (p[:, 1] >= y_min) & (p[:, 1] <= y_max)

    def flat_index(self, points_enu_m: FloatArray) -> IntArray:
        """Row-major cell index of each point, ``-1`` for points outside the grid."""
        p = np.atleast_2d(points_enu_m)
        ix = np.floor((p[:, 0] - self.x0_m) / self.resolution_m).astype(np.int64)
        iy = np.floor((p[:, 1] - self.y0_m) / self.resolution_m).astype(np.int64)
        # A point exactly on the north or east edge belongs to the last cell.
        ix = np.minimum(ix, self.n_x - 1)
        iy = np.minimum(iy, self.n_y - 1)
        return np.where(self.contains(p), iy * self.n_x + ix, -1)
