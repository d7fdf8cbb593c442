"""The paper's dynamic lost-person model (Cangan et al. 2020, section II-B).

.. math::  m \\ddot{x} + (a \\lVert\\dot x\\rVert - b)\\,\\dot x = \\alpha F^G(x) + \\beta F^R(t)

* ``F^G(x) = grad g(x)``: the terrain gradient (m/m, pointing **uphill**) from the bilinear DEM. With the
  paper's ``alpha = -5`` the force points downhill, so walkers tend **downhill**; ``alpha > 0`` would send
  them uphill.
* ``F^R``: zero-mean isotropic white noise, a fresh 2-D Gaussian per walker and step (so a uniformly
  random direction and a Rayleigh-distributed magnitude), scaled by ``1 / sqrt(dt)`` so that its effect
  does not depend on the time step (unit intensity, N s^0.5).
* ``a``: quadratic drag; ``b``: self-acceleration (negative linear damping); ``m``: inertia.

Integration: semi-implicit Euler in float32 torch (twice as fast as numpy here) with ``time_step_s``
(default 2 s; a walker moves well under one 10 m cell per step at the speeds this model reaches).
Walkers start at rest at the LKP. The duration is set by
the caller's snapshot times (the scenario's search window). Boundary: the domain is open; beyond the grid
the terrain is continued with its edge gradient, walkers may leave and come back, and those outside at a
given time form the heatmap's ``outside_mass``. An optional mobile time (Weibull, off by default) freezes
each walker after it stops, as lost-person statistics suggest.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from planner.lost_person.base import ProgressFn, WalkerTracks, check_simulation_inputs
from planner.params import DynamicWalkerParams
from planner.terrain import Terrain

if TYPE_CHECKING:
    import torch

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class DynamicWalkerModel:
    """Vectorised Monte Carlo of the paper's force model."""

    params: DynamicWalkerParams = DynamicWalkerParams()

    @property
    def name(self) -> str:
        return "dynamic"

    def simulate(
        self,
        terrain: Terrain,
        lkp_enu_m: FloatArray,
        n_walkers: int,
        times_s: FloatArray,
        rng: np.random.Generator,
        progress: ProgressFn | None = None,
    ) -> WalkerTracks:
        import torch  # here, not at import time: reading a configuration must not load torch

        check_simulation_inputs(n_walkers, times_s)
        p = self.params
        dt = p.time_step_s
        n_steps = int(np.ceil(float(times_s[-1]) / dt - 1e-9))
        lookup = _GradientLookup(terrain)
        gen = torch.Generator().manual_seed(int(rng.integers(0, 2**62)))
        x = torch.tensor(np.asarray(lkp_enu_m, dtype=np.float32)).repeat(n_walkers, 1)
        v = torch.zeros_like(x)
        noise = torch.empty_like(x)
        stop_s = self._stop_times_s(n_walkers, rng)
        out = np.empty((len(times_s), n_walkers, 2), dtype=np.float32)
        k_next = _record(out, times_s, 0, 0.0, x)
        noise_scale = p.beta / float(np.sqrt(dt))
        for step in range(1, n_steps + 1):
            t = step * dt
            torch.randn(x.shape, generator=gen, out=noise)
            speed = torch.linalg.vector_norm(v, dim=1, keepdim=True)
            force = lookup(x).mul_(p.alpha).add_(noise, alpha=noise_scale)
            force.sub_((p.friction * speed - p.self_acceleration) * v)
            v.add_(force, alpha=dt / p.mass_kg)
            if stop_s is not None:
                v[stop_s < t] = 0.0
            x.add_(v, alpha=dt)
            k_next = _record(out, times_s, k_next, t, x)
            if progress is not None and step % 100 == 0:
                progress(step / n_steps)
        return WalkerTracks(np.asarray(times_s, dtype=np.float64), out, self.name)

    def _stop_times_s(self, n_walkers: int, rng: np.random.Generator) -> torch.Tensor | None:
        import torch

        p = self.params
        if p.mobile_time_scale_s <= 0:
            return None
        return torch.tensor(p.mobile_time_scale_s * rng.weibull(p.mobile_time_shape, n_walkers))


class _GradientLookup:
    """Terrain gradient on a grid ``_UPSAMPLE`` times finer than the DEM, read by nearest cell.

    The fine grid holds the bilinear interpolation of the DEM gradient, so a nearest lookup matches the
    bilinear one to within a quarter cell, at a fraction of its cost; indices are clamped, which continues
    the edge gradient beyond the grid.
    """

    def __init__(self, terrain: Terrain) -> None:
        import torch

        g = terrain.grid
        self.h_m = g.resolution_m / _UPSAMPLE
        self.n_x, self.n_y = g.n_x * _UPSAMPLE, g.n_y * _UPSAMPLE
        self.x0_m, self.y0_m = g.x0_m, g.y0_m
        xs = g.x0_m + (np.arange(self.n_x) + 0.5) * self.h_m
        ys = g.y0_m + (np.arange(self.n_y) + 0.5) * self.h_m
        xx, yy = np.meshgrid(xs, ys)
        fine = terrain.gradient_at(np.stack([xx.ravel(), yy.ravel()], axis=1))
        self.table = torch.tensor(fine, dtype=torch.float32)
        self.origin = torch.tensor([g.x0_m, g.y0_m], dtype=torch.float32)

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        f = ((x - self.origin) / self.h_m).long()
        ix = f[:, 0].clamp_(0, self.n_x - 1)
        iy = f[:, 1].clamp_(0, self.n_y - 1)
        return self.table.index_select(0, iy * self.n_x + ix)


_UPSAMPLE = 4


def _record(out: NDArray[np.float32], times_s: FloatArray, k: int, t: float, x: torch.Tensor) -> int:
    """Store ``x`` for every snapshot time reached by ``t``; return the next snapshot index."""
    while k < len(times_s) and times_s[k] <= t + 1e-9:
        out[k] = x.numpy()
        k += 1
    return k
