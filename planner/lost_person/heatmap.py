"""Probability heatmaps on the planning grid from Monte Carlo walker positions.

``p_c = (1 / N_in) * #{walkers in cell c}`` (optionally Gaussian-smoothed), so the map sums to 1 over the
grid; the share of walkers outside the grid is kept separately as ``outside_mass``. The planner-math
reference (section 1) asks for positions at the planning time, not the per-step occupancy the research
code accumulated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.errors import PlannerError, require
from planner.grid import GridSpec
from planner.lost_person.base import WalkerTracks
from planner.smoothing import gaussian_smooth

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class Heatmap:
    """Lost-person probability per cell.

    probability: ``(n_y, n_x)``, non-negative, sums to 1 over the grid.
    outside_mass: fraction of all walkers that were outside the grid (0..1).
    n_walkers: walkers the map was built from.
    """

    grid: GridSpec
    probability: FloatArray
    outside_mass: float
    n_walkers: int

    def __post_init__(self) -> None:
        require(self.probability.shape == self.grid.shape, "probability", "must have the grid's shape")
        require(0.0 <= self.outside_mass <= 1.0, "outside_mass", f"must be in [0, 1], got {self.outside_mass}")

    @property
    def inside_mass(self) -> float:
        """Probability that the person is inside the grid at all: ``1 - outside_mass``."""
        return 1.0 - self.outside_mass

    def absolute(self) -> FloatArray:
        """``(n_y, n_x)`` probability of the person being in each cell (sums to ``inside_mass``)."""
        return self.probability * self.inside_mass


def heatmap_from_positions(
    grid: GridSpec,
    positions_enu_m: NDArray[np.floating],
    smooth_sigma_cells: float = 0.0,
    weights: FloatArray | None = None,
) -> Heatmap:
    """Histogram ``(n, 2)`` positions onto ``grid``, each counted once or with its ``(n,)`` weight (e.g. a
    belief's); ``outside_mass`` is the weight outside the grid over the whole weight.

    The optional Gaussian smoothing (standard deviation in cells) reduces Monte Carlo noise; mass it
    would push over the edge is renormalised back, so the map still sums to 1.
    """
    require(smooth_sigma_cells >= 0, "smooth_sigma_cells", f"must be >= 0 cells, got {smooth_sigma_cells}")
    pts = np.asarray(positions_enu_m, dtype=np.float64).reshape(-1, 2)
    w = np.ones(len(pts)) if weights is None else np.asarray(weights, dtype=np.float64)
    require(w.shape == (len(pts),), "weights", f"must be one per position ({len(pts)}), got shape {w.shape}")
    idx = grid.flat_index(pts)
    inside = idx >= 0
    mass_in = float(w[inside].sum())
    if mass_in <= 0:
        raise PlannerError(f"none of {len(pts)} simulated walkers lies inside the search area {grid.extent_m} m")
    cells = np.bincount(idx[inside], weights=w[inside], minlength=grid.n_cells)
    counts = np.asarray(cells, dtype=np.float64).reshape(grid.shape)
    if smooth_sigma_cells > 0:
        counts = gaussian_smooth(counts, smooth_sigma_cells)
    probability = counts / counts.sum()
    return Heatmap(grid, probability, max(0.0, 1.0 - mass_in / float(w.sum())), len(pts))


def window_positions(tracks: WalkerTracks, start_s: float, end_s: float) -> NDArray[np.floating]:
    """``(n, 2)`` walker positions pooled over the snapshots in ``[start_s, end_s]`` (the positions at
    ``start_s`` when no snapshot falls inside)."""
    sel = (tracks.times_s >= start_s - 1e-9) & (tracks.times_s <= end_s + 1e-9)
    return tracks.positions_enu_m[sel].reshape(-1, 2) if np.any(sel) else tracks.positions_at(start_s)


def heatmap_over_window(
    grid: GridSpec, tracks: WalkerTracks, start_s: float, end_s: float, smooth_sigma_cells: float = 0.0
) -> Heatmap:
    """Heatmap of positions pooled over the snapshots in ``[start_s, end_s]`` (time-averaged belief)."""
    hm = heatmap_from_positions(grid, window_positions(tracks, start_s, end_s), smooth_sigma_cells)
    return Heatmap(grid, hm.probability, hm.outside_mass, tracks.n_walkers)
