"""The GP posterior over the grid's cells, tiled for locality, with the searcher data factored once.

:class:`GroundPosterior` owns the test cells (those that matter for the risk), the fixed searcher
pseudo-measurements and their per-tile factorisation; :meth:`GroundPosterior.posterior` adds the moving
UAV samples with the exact Schur update of :mod:`planner.gp`, only on the tiles the UAVs reach.
Coordinates are taken relative to each tile's centre, which keeps the squared distances exact.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import torch
from numpy.typing import NDArray

from planner.gp import FixedConditioning, Observations, QueryCells, condition_on_fixed, update_with_moving
from planner.grid import GridSpec
from planner.params import TilingParams
from planner.tiles import TileLayout, make_tiles, padded_membership, points_near_tiles

Tensor = torch.Tensor
FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class PointSet:
    """Training points as numpy arrays: ``xy (n, 2)``, ``lengthscale (n,)``, ``noise (n,)``, ``y (n,)``."""

    xy: FloatArray
    lengthscale: FloatArray
    noise: FloatArray
    y: FloatArray

    @classmethod
    def empty(cls) -> PointSet:
        return cls(np.zeros((0, 2)), np.zeros(0), np.zeros(0), np.zeros(0))


class GroundPosterior:
    """Posterior variance and mean at ``cell_indices`` of ``grid`` given searchers and UAV samples."""

    def __init__(
        self,
        grid: GridSpec,
        cell_indices: NDArray[np.int64],
        ground_lengthscale_m: float,
        fixed: PointSet,
        tiling: TilingParams,
    ) -> None:
        """``cell_indices``: flat indices of ``grid`` to model; ``fixed``: the searcher points."""
        self.grid = grid
        self.cell_indices = np.asarray(cell_indices, dtype=np.int64)
        n = len(self.cell_indices)
        tile_cells = n if n <= tiling.single_tile_max_cells else tiling.tile_cells
        halo = np.inf if n <= tiling.single_tile_max_cells else tiling.halo_m
        self.layout: TileLayout = make_tiles(grid, self.cell_indices, tile_cells, halo)
        # Position of each tile slot in the caller's cell order, for scattering results back.
        slot_of_cell = {int(c): i for i, c in enumerate(self.cell_indices)}
        cells = self.layout.cells
        self.slot = np.array([[slot_of_cell.get(int(c), 0) for c in row] for row in cells], dtype=np.int64)
        self.slot_mask = cells >= 0
        centres = grid.cell_centres_enu_m()[np.maximum(cells, 0)]
        self.centre = torch.tensor(self.layout.centre).unsqueeze(1)
        self.cells = QueryCells(
            torch.tensor(centres) - self.centre,
            torch.full(cells.shape, float(ground_lengthscale_m), dtype=torch.float64),
        )
        fixed_halo = np.inf
        if np.isfinite(halo) and len(fixed.y):
            fixed_halo = tiling.fixed_halo_sigmas * float(
                np.sqrt(ground_lengthscale_m**2 + fixed.lengthscale.max() ** 2)
            )
        self.fixed_cond: FixedConditioning = condition_on_fixed(self.cells, self._fixed_observations(fixed, fixed_halo))
        self.fixed_counts = self.fixed_cond.fixed.mask.sum(dim=1).numpy().astype(np.int64)
        self._flat_slot = torch.tensor(self.slot[self.slot_mask])
        self.var_fixed = self._scatter(self.fixed_cond.var_f).detach()
        self.mean_fixed = self._scatter(self.fixed_cond.mean_f).detach()

    def _fixed_observations(self, fixed: PointSet, halo_m: float) -> Observations:
        layout = replace(self.layout, halo_m=halo_m)
        near = points_near_tiles(layout, fixed.xy) if len(fixed.y) else np.zeros((self.layout.n_tiles, 0), bool)
        n_tiles = self.layout.n_tiles
        m_max = max(1, int(near.sum(axis=1).max()) if near.size else 1)
        index = np.zeros((n_tiles, m_max), dtype=np.int64)
        mask = np.zeros((n_tiles, m_max), dtype=bool)
        for k in range(n_tiles):
            members = np.flatnonzero(near[k]) if near.size else np.zeros(0, np.int64)
            index[k, : len(members)] = members
            mask[k, : len(members)] = True
        return _gather(fixed, index, mask, self.centre)

    def _scatter(self, per_tile: Tensor) -> Tensor:
        """``(n_tiles, t_max)`` values -> ``(n_cells,)`` in the caller's cell order."""
        values = per_tile[torch.tensor(self.slot_mask)]
        out = torch.zeros(len(self.cell_indices), dtype=torch.float64)
        return out.index_put((self._flat_slot,), values)

    def posterior(self, xy: Tensor, lengthscale: Tensor, noise: Tensor, y: Tensor) -> tuple[Tensor, Tensor]:
        """``(variance, mean)`` over the cells after adding moving points ``xy (m, 2)`` (differentiable).

        Active tiles are processed in buckets of similar size, each padded only to its own largest tile
        (moving and fixed points alike), which keeps the padding small when a few tiles are crowded.
        """
        if xy.shape[0] == 0:
            return self.var_fixed, self.mean_fixed
        near = points_near_tiles(self.layout, xy.detach().numpy())
        tile_ids, index, mask = padded_membership(near)
        if len(tile_ids) == 0:
            return self.var_fixed, self.mean_fixed
        var_all, mean_all = self.fixed_cond.var_f, self.fixed_cond.mean_f
        for rows in _buckets(mask.sum(axis=1)):
            t = torch.tensor(tile_ids[rows])
            m_max = max(1, int(mask[rows].sum(axis=1).max()))
            idx = torch.tensor(index[rows, :m_max])
            m = torch.tensor(mask[rows, :m_max], dtype=xy.dtype)
            moving = Observations(xy[idx] - self.centre[t], lengthscale[idx], noise[idx], y[idx], m)
            cond = _select(self.fixed_cond, t, int(self.fixed_counts[tile_ids[rows]].max()))
            cells = QueryCells(self.cells.x[t], self.cells.lengthscale[t])
            var_t, mean_t = update_with_moving(cond, cells, moving)
            var_all = var_all.index_copy(0, t, var_t)
            mean_all = mean_all.index_copy(0, t, mean_t)
        return self._scatter(var_all), self._scatter(mean_all)


def _buckets(sizes: NDArray[np.int64], n_buckets: int = 4) -> list[NDArray[np.int64]]:
    """Rows grouped by size into up to ``n_buckets`` groups of equal count (sorted by size)."""
    order = np.argsort(sizes, kind="stable")
    return [chunk for chunk in np.array_split(order, min(n_buckets, len(order))) if len(chunk)]


def _gather(points: PointSet, index: NDArray[np.int64], mask: NDArray[np.bool_], centre: Tensor) -> Observations:
    f64 = torch.float64
    if len(points.y):
        xy = torch.tensor(points.xy)[index]

        def pick(a: FloatArray) -> Tensor:
            return torch.tensor(a, dtype=f64)[index]
    else:
        xy = torch.zeros(index.shape + (2,), dtype=f64)

        def pick(a: FloatArray) -> Tensor:
            return torch.zeros(index.shape, dtype=f64)

    return Observations(
        xy - centre,
        torch.where(torch.tensor(mask), pick(points.lengthscale), torch.ones(index.shape, dtype=f64)),
        pick(points.noise),
        pick(points.y),
        torch.tensor(mask, dtype=torch.float64),
    )


def _select(cond: FixedConditioning, t: Tensor, n_f: int) -> FixedConditioning:
    """The fixed factors of tiles ``t``, cut to their first ``n_f`` points.

    Real points come first and padding last, so the leading block of the padded Cholesky factor is the
    factor of the real points alone: cutting is exact.
    """
    f = cond.fixed
    n = max(1, n_f)
    return FixedConditioning(
        cond.chol_f[t][:, :n, :n],
        cond.a_mat[t][:, :n],
        cond.a_vec[t][:, :n],
        cond.var_f[t],
        cond.mean_f[t],
        Observations(f.x[t][:, :n], f.lengthscale[t][:, :n], f.noise[t][:, :n], f.y[t][:, :n], f.mask[t][:, :n]),
    )
