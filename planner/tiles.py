"""Morton (Z-order) tiles of the planning grid: the locality that makes large areas tractable.

Cells are grouped into square blocks of about ``tile_cells`` cells, visited in Z-order. A training point
influences a tile only if it lies within ``halo_m`` of the tile's bounding box (truncated covariance:
beyond ``halo_m`` the kernel is below ``exp(-halo^2 / (l^2 + l'^2))``, negligible for a halo of 3 lengthscales).
Each tile then gets its own small dense GP, batched across tiles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.grid import GridSpec

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def _spread_bits(n: IntArray) -> IntArray:
    n = n.astype(np.int64) & 0xFFFF
    for shift, mask in ((8, 0x00FF00FF), (4, 0x0F0F0F0F), (2, 0x33333333), (1, 0x55555555)):
        n = (n | (n << shift)) & mask
    return n


def morton_codes(ix: IntArray, iy: IntArray) -> IntArray:
    """Z-order code interleaving the bits of column ``ix`` (even bits) and row ``iy`` (odd bits)."""
    return np.asarray(_spread_bits(ix) | (_spread_bits(iy) << 1))


@dataclass(frozen=True, slots=True)
class TileLayout:
    """Cells grouped into tiles.

    cells: ``(n_tiles, t_max)`` flat grid indices, ``-1`` for padding; bbox: ``(n_tiles, 4)`` of
    ``x_min, x_max, y_min, y_max`` (cell centres, metres); centre: ``(n_tiles, 2)``; halo_m: influence radius.
    """

    cells: IntArray
    bbox: FloatArray
    centre: FloatArray
    halo_m: float

    @property
    def n_tiles(self) -> int:
        return int(self.cells.shape[0])


def make_tiles(grid: GridSpec, cell_indices: IntArray, tile_cells: int, halo_m: float) -> TileLayout:
    """Square blocks of about ``tile_cells`` cells holding the chosen ``cell_indices``, in Morton order.

    Blocks, not chunks of the Z-curve: on grids that are not power-of-two aligned, or with only the
    heavy cells chosen, consecutive Z-curve chunks can straddle distant parts of the grid, while a block
    is always compact. The blocks themselves are visited along the Z-curve (cache locality).
    """
    idx = np.asarray(cell_indices, dtype=np.int64)
    iy, ix = np.divmod(idx, grid.n_x)
    side = max(1, int(round(np.sqrt(tile_cells))))
    if len(idx) <= tile_cells:
        side = max(grid.n_x, grid.n_y)
    by, bx = iy // side, ix // side
    block = morton_codes(bx, by)
    order = np.lexsort((idx, block))
    idx, block = idx[order], block[order]
    starts = np.flatnonzero(np.concatenate([[True], block[1:] != block[:-1]]))
    ends = np.concatenate([starts[1:], [len(idx)]])
    t_max = int((ends - starts).max())
    cells = np.full((len(starts), t_max), -1, dtype=np.int64)
    for k, (a, b) in enumerate(zip(starts, ends, strict=True)):
        cells[k, : b - a] = idx[a:b]
    centres = grid.cell_centres_enu_m()
    bbox = np.empty((len(starts), 4))
    for k in range(len(starts)):
        pts = centres[cells[k][cells[k] >= 0]]
        bbox[k] = [pts[:, 0].min(), pts[:, 0].max(), pts[:, 1].min(), pts[:, 1].max()]
    centre = np.column_stack([(bbox[:, 0] + bbox[:, 1]) / 2, (bbox[:, 2] + bbox[:, 3]) / 2])
    return TileLayout(cells, bbox, centre, float(halo_m))


def points_near_tiles(layout: TileLayout, points_enu_m: FloatArray) -> NDArray[np.bool_]:
    """``(n_tiles, m)``: which points lie within the halo of each tile's bounding box."""
    p = np.atleast_2d(points_enu_m)
    b = layout.bbox
    h = layout.halo_m
    dx = np.maximum(np.maximum(b[:, 0:1] - p[None, :, 0], p[None, :, 0] - b[:, 1:2]), 0.0)
    dy = np.maximum(np.maximum(b[:, 2:3] - p[None, :, 1], p[None, :, 1] - b[:, 3:4]), 0.0)
    return np.asarray(dx * dx + dy * dy <= h * h)


def padded_membership(near: NDArray[np.bool_]) -> tuple[IntArray, IntArray, NDArray[np.bool_]]:
    """For the tiles with at least one point: ``(tile_ids, point_index (n_a, m_max), mask)``.

    Padding entries of ``point_index`` are 0 and masked out.
    """
    counts = near.sum(axis=1)
    tile_ids = np.flatnonzero(counts > 0)
    if len(tile_ids) == 0:
        return tile_ids, np.zeros((0, 1), dtype=np.int64), np.zeros((0, 1), dtype=bool)
    m_max = int(counts[tile_ids].max())
    index = np.zeros((len(tile_ids), m_max), dtype=np.int64)
    mask = np.zeros((len(tile_ids), m_max), dtype=bool)
    rows, cols = np.nonzero(near[tile_ids])
    # Position of each entry within its row: running count per row.
    starts = np.concatenate([[0], np.cumsum(counts[tile_ids])[:-1]])
    pos = np.arange(len(rows)) - starts[rows]
    index[rows, pos] = cols
    mask[rows, pos] = True
    return tile_ids, index, mask
