"""A lost-person model calibrated to distance-ring statistics (ISRID-style, Koester 2008).

Each walker draws

* its final straight-line distance ``D`` from the LKP, from the quantile function that passes exactly
  through the given 25/50/75/95 % rings (log-distance linear in the normal score between the rings,
  lognormal tails outside them), so the model reproduces its own rings by construction;
* a bearing, uniform unless ``downhill_bias > 0`` prefers end points lower than the LKP (among four
  uniformly drawn candidates, weight ``exp(-bias * dz / sigma_z)``; lost-person data put 32-48 % of hikers
  uphill of the IPP, so keep the bias mild);
* a tortuous route: a correlated random walk of ``path_steps`` equal steps whose heading diffuses by
  ``heading_sigma_rad`` per step, rotated and scaled so that it ends at distance ``D`` on that bearing;
* a mobile time from a Weibull distribution; the walker travels its route at constant speed over
  ``max(mobile time, route length / max_speed_m_s)`` and then stays put.

The rings themselves are configuration, not built in: supply the category statistics your agency uses
(see ``docs/lost-person-models.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.special import ndtri

from planner.errors import require
from planner.lost_person.base import ProgressFn, WalkerTracks, check_simulation_inputs
from planner.terrain import Terrain

FloatArray = NDArray[np.float64]
RING_PROBABILITIES = (0.25, 0.50, 0.75, 0.95)
_RING_Z = ndtri(np.array(RING_PROBABILITIES))


@dataclass(frozen=True, slots=True)
class RingDistanceParams:
    """Calibration of the ring model.

    distance_quantiles_km: straight-line distances from the LKP holding 25/50/75/95 % of finds, km.
    mobile_time_scale_s, mobile_time_shape: Weibull distribution of the time spent moving.
    max_speed_m_s: fastest sustained walking speed along the route.
    heading_sigma_rad: heading random-walk step (route tortuosity).
    path_steps: route resolution.
    downhill_bias: preference for ending below the LKP (0 = none).
    """

    distance_quantiles_km: tuple[float, ...]
    mobile_time_scale_s: float = 3.0 * 3600.0
    mobile_time_shape: float = 0.8
    max_speed_m_s: float = 1.2
    heading_sigma_rad: float = 0.35
    path_steps: int = 48
    downhill_bias: float = 0.3

    def __post_init__(self) -> None:
        q = np.asarray(self.distance_quantiles_km, dtype=np.float64)
        field = "lost_person.ring.distance_quantiles_km"
        require(q.shape == (4,), field, f"needs the 25/50/75/95 % distances in km, got {list(q)}")
        require(bool(np.all(q > 0)), field, f"distances must be > 0 km, got {list(q)}")
        require(bool(np.all(np.diff(q) > 0)), field, f"distances must increase, got {list(q)} km")
        require(self.mobile_time_scale_s > 0, "lost_person.ring.mobile_time_scale_s", "must be > 0 s")
        require(self.mobile_time_shape > 0, "lost_person.ring.mobile_time_shape", "must be > 0")
        require(self.max_speed_m_s > 0, "lost_person.ring.max_speed_m_s", "must be > 0 m/s")
        require(self.path_steps >= 2, "lost_person.ring.path_steps", "must be >= 2")
        require(self.heading_sigma_rad >= 0, "lost_person.ring.heading_sigma_rad", "must be >= 0 rad")


def distance_from_normal_score_m(z: FloatArray, params: RingDistanceParams) -> FloatArray:
    """Map standard normal scores to distances through the rings, metres."""
    log_q = np.log(np.asarray(params.distance_quantiles_km, dtype=np.float64) * 1000.0)
    slope_lo = (log_q[1] - log_q[0]) / (_RING_Z[1] - _RING_Z[0])
    slope_hi = (log_q[3] - log_q[2]) / (_RING_Z[3] - _RING_Z[2])
    inner = np.interp(z, _RING_Z, log_q)
    below = log_q[0] + slope_lo * (z - _RING_Z[0])
    above = log_q[3] + slope_hi * (z - _RING_Z[3])
    return np.asarray(np.exp(np.where(z < _RING_Z[0], below, np.where(z > _RING_Z[3], above, inner))))


@dataclass(frozen=True, slots=True)
class RingDistanceModel:
    """Vectorised ring-calibrated Monte Carlo (see module docstring)."""

    params: RingDistanceParams

    @property
    def name(self) -> str:
        return "ring"

    def simulate(
        self,
        terrain: Terrain,
        lkp_enu_m: FloatArray,
        n_walkers: int,
        times_s: FloatArray,
        rng: np.random.Generator,
        progress: ProgressFn | None = None,
    ) -> WalkerTracks:
        check_simulation_inputs(n_walkers, times_s)
        p = self.params
        lkp = np.asarray(lkp_enu_m, dtype=np.float64)
        distance_m = distance_from_normal_score_m(rng.standard_normal(n_walkers), p)
        bearing = self._bearings(terrain, lkp, distance_m, rng)
        route = _routes(distance_m, bearing, p, rng)
        route_length_m = distance_m * _tortuosity(route)
        mobile_s = p.mobile_time_scale_s * rng.weibull(p.mobile_time_shape, n_walkers)
        travel_s = np.maximum(mobile_s, route_length_m / p.max_speed_m_s)
        out = np.empty((len(times_s), n_walkers, 2), dtype=np.float32)
        for k, t in enumerate(times_s):
            out[k] = lkp + _along_route(route, np.minimum(t / travel_s, 1.0))
            if progress is not None:
                progress((k + 1) / len(times_s))
        return WalkerTracks(np.asarray(times_s, dtype=np.float64), out, self.name)

    def _bearings(
        self, terrain: Terrain, lkp: FloatArray, distance_m: FloatArray, rng: np.random.Generator
    ) -> FloatArray:
        n = len(distance_m)
        candidates = rng.uniform(0.0, 2.0 * np.pi, (n, 4))
        if self.params.downhill_bias <= 0:
            return np.asarray(candidates[:, 0])
        grid = terrain.grid
        probe_m = np.minimum(distance_m, 0.5 * np.hypot(grid.size_x_m, grid.size_y_m))[:, None]
        ends = lkp + np.stack([np.cos(candidates), np.sin(candidates)], axis=-1) * probe_m[..., None]
        dz = terrain.elevation_at(ends.reshape(-1, 2)).reshape(n, 4) - terrain.elevation_at(lkp[None, :])[0]
        sigma_z = max(float(np.std(terrain.elevation_amsl_m)), 1.0)
        weights = np.exp(-self.params.downhill_bias * dz / sigma_z)
        cum = np.cumsum(weights, axis=1)
        pick = (rng.uniform(size=(n, 1)) * cum[:, -1:] > cum).sum(axis=1)
        return np.asarray(candidates[np.arange(n), np.minimum(pick, 3)])


def _routes(distance_m: FloatArray, bearing: FloatArray, p: RingDistanceParams, rng: np.random.Generator) -> FloatArray:
    """``(n, path_steps + 1, 2)`` routes from the origin ending at ``distance_m`` on ``bearing``."""
    n = len(distance_m)
    heading = np.cumsum(rng.normal(0.0, p.heading_sigma_rad, (n, p.path_steps)), axis=1)
    steps = np.stack([np.cos(heading), np.sin(heading)], axis=-1)
    route = np.concatenate([np.zeros((n, 1, 2)), np.cumsum(steps, axis=1)], axis=1)
    end = route[:, -1, :]
    rotation = bearing - np.arctan2(end[:, 1], end[:, 0])
    scale = distance_m / np.maximum(np.linalg.norm(end, axis=1), 1e-9)
    c, s = np.cos(rotation) * scale, np.sin(rotation) * scale
    x, y = route[..., 0], route[..., 1]
    return np.stack([c[:, None] * x - s[:, None] * y, s[:, None] * x + c[:, None] * y], axis=-1)


def _tortuosity(route: FloatArray) -> FloatArray:
    """Route length over straight-line distance, ``(n,)``."""
    seg = np.linalg.norm(np.diff(route, axis=1), axis=2).sum(axis=1)
    return np.asarray(seg / np.maximum(np.linalg.norm(route[:, -1, :], axis=1), 1e-9))


def _along_route(route: FloatArray, fraction: FloatArray) -> FloatArray:
    """Position at ``fraction`` (0..1) of each route's length (equal steps), ``(n, 2)``."""
    n_seg = route.shape[1] - 1
    f = fraction * n_seg
    i = np.minimum(f.astype(np.int64), n_seg - 1)
    w = (f - i)[:, None]
    rows = np.arange(len(route))
    return np.asarray((1.0 - w) * route[rows, i] + w * route[rows, i + 1])
