"""Risk: how much of the lost-person belief is left unexplained after searchers and UAVs.

Two formulas over the posterior at the ground cells ``c``:

* ``weighted`` (default, chosen by the search-effectiveness evaluator, see README):
  ``R_p = sum_c p_c sigma^2_c / sum_c p_c``, the expected posterior variance at the lost person's
  location; in [0, 1], linear in the heatmap ``p``. Cells with negligible ``p`` are dropped
  (``mass_fraction``) since they cannot change it.
* ``paper``: the original code's ``R = sum_c sigma^2_c / (1 + mu_c^2)``, with GP targets ``y`` the
  min-max normalised heatmap at each training point, over every cell.

Searcher tracks enter as near-ground pseudo-measurements every ``searcher_spacing_m`` with the searcher
lengthscale and the noise ``searcher_noise * sample_spacing_m / searcher_spacing_m``; UAV samples carry
the footprint lengthscale ``l(h)`` and the noise ``sigma^2(h) * sample_spacing_m / ds`` of the path length
``ds`` each stands for. Either way the information per metre of track does not depend on the sampling.
"""

from __future__ import annotations

import numpy as np
import torch
from numpy.typing import NDArray

from planner.grid import GridSpec
from planner.ground_posterior import GroundPosterior, PointSet
from planner.params import RiskParams, SensorParams, TilingParams
from planner.searcher import SearcherTrack

Tensor = torch.Tensor
FloatArray = NDArray[np.float64]


def weighted_risk(variance: Tensor, weights: Tensor) -> Tensor:
    """``sum p sigma^2 / sum p``."""
    return torch.sum(weights * variance) / torch.sum(weights)


def paper_risk(variance: Tensor, mean: Tensor) -> Tensor:
    """``sum sigma^2 / (1 + mu^2)`` (the research code's form)."""
    return torch.sum(variance / (1.0 + mean * mean))


def heavy_cells(probability: FloatArray, mass_fraction: float) -> NDArray[np.int64]:
    """Flat indices of the fewest cells holding ``mass_fraction`` of the map (all cells for 1)."""
    flat = probability.ravel()
    if mass_fraction >= 1.0:
        return np.arange(len(flat))
    order = np.argsort(flat)[::-1]
    cum = np.cumsum(flat[order])
    n = int(np.searchsorted(cum, mass_fraction * cum[-1])) + 1
    return np.sort(order[: max(n, 1)])


def searcher_points(
    tracks: tuple[SearcherTrack, ...],
    sensor: SensorParams,
    horizon_s: float,
    target: FloatArray,
    grid: GridSpec,
    spacing_m: float,
) -> PointSet:
    """Searcher pseudo-measurements every ``spacing_m`` along each track up to ``horizon_s``."""
    xy_parts = []
    for t in tracks:
        pos = t.positions_enu_m[t.times_s <= horizon_s]
        if len(pos) < 2:
            continue
        steps = np.linalg.norm(np.diff(pos, axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(steps)])
        s = np.arange(0.0, cum[-1], spacing_m)
        xy_parts.append(np.column_stack([np.interp(s, cum, pos[:, 0]), np.interp(s, cum, pos[:, 1])]))
    if not xy_parts:
        return PointSet.empty()
    xy = np.vstack(xy_parts)
    n = len(xy)
    y = target.ravel()[np.maximum(grid.flat_index(xy), 0)]
    noise = sensor.searcher_noise * sensor.sample_spacing_m / spacing_m
    return PointSet(xy, np.full(n, sensor.searcher_lengthscale_m()), np.full(n, noise), y)


def coarsen(grid: GridSpec, probability: FloatArray, factor: int) -> tuple[GridSpec, FloatArray]:
    """Blocks of ``factor x factor`` cells: the coarse grid and the probability summed per block."""
    if factor <= 1:
        return grid, np.asarray(probability, dtype=np.float64)
    n_y, n_x = -(-grid.n_y // factor), -(-grid.n_x // factor)
    padded = np.zeros((n_y * factor, n_x * factor))
    padded[: grid.n_y, : grid.n_x] = probability
    coarse = padded.reshape(n_y, factor, n_x, factor).sum(axis=(1, 3))
    return GridSpec(grid.x0_m, grid.y0_m, grid.resolution_m * factor, max(n_x, 2), max(n_y, 2)), coarse


class RiskModel:
    """The risk of any set of UAV samples, for one incident (searchers factored once).

    The posterior is evaluated on cells no finer than the ground lengthscale (blocks of the planning grid
    when its cells are smaller): sampling a field of correlation length ``l0`` more densely changes the
    weighted risk by little and costs a lot.
    """

    def __init__(
        self,
        grid: GridSpec,
        probability: FloatArray,
        searcher_tracks: tuple[SearcherTrack, ...],
        sensor: SensorParams,
        params: RiskParams,
        tiling: TilingParams,
    ) -> None:
        self.fine_grid = grid
        self.factor = max(1, int(sensor.ground_lengthscale_m // grid.resolution_m))
        grid, probability = coarsen(grid, probability, self.factor)
        self.grid, self.sensor, self.params = grid, sensor, params
        p = np.asarray(probability, dtype=np.float64)
        self.target = (p - p.min()) / max(float(p.max() - p.min()), 1e-300)
        mass = params.mass_fraction if params.kind == "weighted" else 1.0
        self.cells = heavy_cells(p, mass)
        fixed = searcher_points(
            searcher_tracks, sensor, params.searcher_horizon_s, self.target, grid, params.searcher_spacing_m
        )
        self.posterior_model = GroundPosterior(grid, self.cells, sensor.ground_lengthscale_m, fixed, tiling)
        self.weights = torch.tensor(p.ravel()[self.cells])
        self.n_searcher_points = len(fixed.y)
        self.no_uav_risk = float(self._risk(self.posterior_model.var_fixed, self.posterior_model.mean_fixed))

    def _risk(self, variance: Tensor, mean: Tensor) -> Tensor:
        if self.params.kind == "paper":
            return paper_risk(variance, mean)
        return weighted_risk(variance, self.weights)

    def posterior(self, points: Tensor, ds_m: Tensor) -> tuple[Tensor, Tensor]:
        """Posterior ``(variance, mean)`` at the modelled cells after UAV samples ``points (m, 3)``
        ``[x, y, alt_agl]`` standing for ``ds_m (m,)`` metres of path each."""
        if points.shape[0] == 0:
            return self.posterior_model.var_fixed, self.posterior_model.mean_fixed
        h = points[:, 2]
        spacing = self.sensor.sample_spacing_m
        noise = self.sensor.noise_variance(h) * spacing / torch.clamp(ds_m, min=0.05 * spacing)
        idx = self.grid.flat_index(points[:, :2].detach().numpy())
        y = torch.tensor(self.target.ravel()[np.maximum(idx, 0)] * (idx >= 0))
        return self.posterior_model.posterior(points[:, :2], self.sensor.lengthscale_m(h), noise, y)

    def risk(self, points: Tensor, ds_m: Tensor) -> Tensor:
        """Risk after the UAV samples (see :meth:`posterior`); differentiable in ``points`` and ``ds_m``."""
        return self._risk(*self.posterior(points, ds_m))

    def variance_map(self, points: Tensor, ds_m: Tensor) -> FloatArray:
        """Posterior variance on the planning grid, ``(n_y, n_x)`` (1 where no cell was modelled)."""
        out = np.ones(self.grid.n_cells)
        with torch.no_grad():
            var, _ = self.posterior(points, ds_m)
        out[self.cells] = var.numpy()
        k = self.factor
        fine = np.repeat(np.repeat(out.reshape(self.grid.shape), k, axis=0), k, axis=1)
        return np.asarray(fine[: self.fine_grid.n_y, : self.fine_grid.n_x])
