"""Probability of success (POS) of a plan against a moving lost person: the search-theoretic objective.

Particles from the planning lost-person model carry their own time-stamped tracks (``WalkerTracks``). Every
sensor accumulates a detection *hazard* on every particle while the particle is in its footprint, so repeated
passes saturate instead of adding up:

    POS = sum_i w_i (1 - exp(-Lambda_i)),    Lambda_i = Lambda_i^searchers + sum_uav sum_m lambda_im

* a UAV sample ``m`` (position ``p_m``, height ``h_m`` above the terrain, path length ``ds_m``, time
  ``t_m = s_m / v`` since the search start) sees a square footprint of half-width ``R(h) = h tan(fov / 2)``
  aligned with its track; a particle there gains ``lambda_im = H(h_m) k_along k_cross ds_m / (2 R(h_m))``, so
  that one straight pass over a particle anywhere inside the swath ``2 R`` adds ``H(h) = -ln(1 - p(h))``: the
  pass detects with ``p(h) = p_max 2^-(h / h_half)^2``. ``k_along`` and ``k_cross`` are logistic edges of
  width ``edge_softness R`` (the footprint's smooth edge makes POS differentiable in the path);
* the anticipated searchers add their hazard once, up front (radius ``searcher_radius_m``, ``searcher_p``
  per pass), so the UAVs are credited only with what the searchers would leave unfound.

Particle positions at ``t_m`` are interpolated between the model's snapshots; the sample times are treated as
constants within one gradient step (they move little with the path, and the snapshots are a minute apart).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from numpy.typing import NDArray

from planner import chain as chain_ops
from planner.errors import require
from planner.lost_person import WalkerTracks
from planner.searcher import SearcherTrack

Tensor = torch.Tensor
F64 = torch.float64
FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class DetectionModel:
    """The planner's detection model (``[planner.detection]``).

    camera_fov_deg: full field of view of the downward camera; the footprint half-width is ``h tan(fov / 2)``.
    uav_p_max, uav_half_alt_m: per-pass detection ``p(h) = p_max 2^-(h / h_half)^2``.
    searcher_radius_m, searcher_p: ground searchers detect within this distance, with this probability per pass.
    edge_softness: width of the footprint's logistic edge, as a fraction of its half-width.
    """

    camera_fov_deg: float = 60.0
    uav_p_max: float = 0.95
    uav_half_alt_m: float = 70.0
    searcher_radius_m: float = 10.0
    searcher_p: float = 0.7
    edge_softness: float = 0.1

    def __post_init__(self) -> None:
        require(0 < self.camera_fov_deg < 170, "planner.detection.camera_fov_deg", "must be in (0, 170) deg")
        require(0 < self.uav_p_max < 1, "planner.detection.uav_p_max", "must be in (0, 1)")
        require(self.uav_half_alt_m > 0, "planner.detection.uav_half_alt_m", "must be > 0 m")
        require(self.searcher_radius_m > 0, "planner.detection.searcher_radius_m", "must be > 0 m")
        require(0 <= self.searcher_p < 1, "planner.detection.searcher_p", "must be in [0, 1)")
        require(0 < self.edge_softness <= 1, "planner.detection.edge_softness", "must be in (0, 1]")

    @property
    def half_tan(self) -> float:
        return math.tan(math.radians(self.camera_fov_deg) / 2.0)

    def pass_probability(self, alt_agl_m: FloatArray | float) -> FloatArray:
        """``p(h)``: probability that one pass over a person detects them."""
        return np.asarray(self.uav_p_max * np.exp2(-((np.asarray(alt_agl_m) / self.uav_half_alt_m) ** 2)))

    def pass_hazard(self, alt_agl_m: Tensor) -> Tensor:
        """``H(h) = -ln(1 - p(h))`` (a tensor; differentiable in altitude)."""
        p = self.uav_p_max * torch.exp2(-((alt_agl_m / self.uav_half_alt_m) ** 2))
        return -torch.log1p(-p)

    def sweep_width_m(self, alt_agl_m: FloatArray | float) -> FloatArray:
        """Effective sweep width ``2 h tan(fov / 2) p(h)``: peaks at ``h = h_half / sqrt(2 ln 2)``."""
        h = np.asarray(alt_agl_m, dtype=np.float64)
        return np.asarray(2.0 * h * self.half_tan * self.pass_probability(h))


@dataclass(frozen=True)
class Particles:
    """Weighted lost-person particles over the flight window.

    times_s: ``(n_t,)`` snapshot times since the search start; positions_enu_m: ``(n_t, n, 2)``;
    weight: ``(n,)`` summing to the belief's mass inside the area (particles outside can never be found);
    searcher_hazard: ``(n,)`` what the anticipated searchers accumulate on each particle over the search.
    """

    times_s: FloatArray
    positions_enu_m: Tensor
    weight: Tensor
    searcher_hazard: Tensor

    @property
    def n(self) -> int:
        return int(self.weight.shape[0])

    def at(self, t_s: Tensor) -> Tensor:
        """``(M, n, 2)`` positions at the times ``t_s (M,)`` (linear between snapshots, clamped)."""
        times = torch.as_tensor(self.times_s, dtype=F64)
        t = torch.clamp(t_s.detach(), float(times[0]), float(times[-1]))
        k = torch.clamp(torch.searchsorted(times, t, right=True) - 1, 0, len(times) - 2) if len(times) > 1 else None
        if k is None:
            return self.positions_enu_m[0].expand(len(t), -1, -1)
        w = ((t - times[k]) / (times[k + 1] - times[k]))[:, None, None]
        return (1.0 - w) * self.positions_enu_m[k] + w * self.positions_enu_m[k + 1]


def make_particles(
    walkers: WalkerTracks,
    search_start_s: float,
    window_s: float,
    n_particles: int,
    searcher_tracks: tuple[SearcherTrack, ...],
    detection: DetectionModel,
    rng: np.random.Generator,
    inside_mass: float = 1.0,
) -> Particles:
    """A random subset of ``n_particles`` walkers over ``[search start, search start + window_s]``, with the
    anticipated searchers' hazard on each (over the whole search, since a person found on foot is found)."""
    pick = np.sort(rng.choice(walkers.n_walkers, size=min(n_particles, walkers.n_walkers), replace=False))
    times = walkers.times_s
    keep = (times >= search_start_s - 1e-9) & (times <= search_start_s + window_s + 1e-9)
    idx = np.flatnonzero(keep)
    lo = max(int(idx[0]) - 1, 0) if len(idx) else int(np.searchsorted(times, search_start_s)) - 1
    hi = min(int(idx[-1]) + 2, len(times)) if len(idx) else lo + 2
    positions = walkers.positions_enu_m[max(lo, 0) : hi, pick].astype(np.float64)
    hazard = searcher_hazard(walkers, pick, search_start_s, searcher_tracks, detection)
    weight = np.full(len(pick), inside_mass / len(pick))
    return Particles(
        times[max(lo, 0) : hi] - search_start_s,
        torch.tensor(positions),
        torch.tensor(weight),
        torch.tensor(hazard),
    )


def searcher_hazard(
    walkers: WalkerTracks,
    pick: NDArray[np.int64],
    search_start_s: float,
    tracks: tuple[SearcherTrack, ...],
    detection: DetectionModel,
    step_m: float = 5.0,
) -> FloatArray:
    """``(len(pick),)`` hazard the searchers accumulate: ``-ln(1 - p)`` per pass within ``searcher_radius_m``,
    a pass being one crossing of the searcher's disc (counted along the track as for the UAVs)."""
    hazard = np.zeros(len(pick))
    per_pass = -math.log1p(-detection.searcher_p)
    r = detection.searcher_radius_m
    for track in tracks:
        xy, t = _resample(track.positions_enu_m, track.times_s, step_m)
        if len(t) < 2:
            continue
        ds = np.linalg.norm(np.diff(xy, axis=0), axis=1)
        mid, tm = 0.5 * (xy[1:] + xy[:-1]), 0.5 * (t[1:] + t[:-1])
        for j in range(0, len(tm), 256):
            people = _walker_positions(walkers, pick, search_start_s + tm[j : j + 256])
            d = np.linalg.norm(people - mid[j : j + 256, None, :], axis=2)
            hazard += per_pass * np.sum((d <= r) * (ds[j : j + 256, None] / (2.0 * r)), axis=0)
    return hazard


def _resample(xy: FloatArray, t: FloatArray, step_m: float) -> tuple[FloatArray, FloatArray]:
    if len(xy) < 2:
        return xy, t
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
    grid = np.linspace(0.0, s[-1], max(int(np.ceil(s[-1] / step_m)) + 1, 2))
    return np.column_stack([np.interp(grid, s, xy[:, 0]), np.interp(grid, s, xy[:, 1])]), np.interp(grid, s, t)


def _walker_positions(walkers: WalkerTracks, pick: NDArray[np.int64], times_s: FloatArray) -> FloatArray:
    t = walkers.times_s
    tc = np.clip(times_s, t[0], t[-1])
    k = np.clip(np.searchsorted(t, tc, side="right") - 1, 0, max(len(t) - 2, 0))
    if len(t) == 1:
        return np.broadcast_to(walkers.positions_enu_m[0, pick], (len(tc), len(pick), 2)).astype(np.float64)
    w = ((tc - t[k]) / (t[k + 1] - t[k]))[:, None, None]
    p0 = walkers.positions_enu_m[k][:, pick].astype(np.float64)
    p1 = walkers.positions_enu_m[k + 1][:, pick].astype(np.float64)
    return np.asarray((1.0 - w) * p0 + w * p1)


def uav_hazard(
    control_points: Tensor, counts: Tensor, speed_m_s: float, particles: Particles, detection: DetectionModel
) -> Tensor:
    """``(n,)`` hazard one UAV path adds to every particle (differentiable in ``control_points``)."""
    pts, ds = chain_ops.sample(control_points, counts)
    heading = chain_ops.tangent_xy(control_points, counts)
    t_s = (torch.cumsum(ds, 0) - 0.5 * ds) / speed_m_s
    h = torch.clamp(pts[:, 2], min=1e-3)
    half = h * detection.half_tan  # (M,)
    rel = particles.at(t_s) - pts[:, None, :2]  # (M, n, 2)
    along = torch.abs(torch.einsum("mnd,md->mn", rel, heading))
    cross = torch.abs(rel[..., 0] * heading[:, None, 1] - rel[..., 1] * heading[:, None, 0])
    soft = detection.edge_softness * half[:, None]
    inside = torch.sigmoid((half[:, None] - along) / soft) * torch.sigmoid((half[:, None] - cross) / soft)
    rate = detection.pass_hazard(h) * ds / (2.0 * half)  # (M,)
    return torch.einsum("mn,m->n", inside, rate)


def pos(hazard: Tensor, particles: Particles) -> Tensor:
    """``sum_i w_i (1 - exp(-(Lambda_i^searchers + hazard_i)))``."""
    return torch.sum(particles.weight * -torch.expm1(-(particles.searcher_hazard + hazard)))


def plan_pos(
    control_points: list[Tensor],
    counts: list[Tensor],
    speeds_m_s: list[float],
    particles: Particles,
    detection: DetectionModel,
) -> Tensor:
    """POS of the whole team (searchers included)."""
    total = torch.zeros(particles.n, dtype=F64)
    for cp, n, v in zip(control_points, counts, speeds_m_s, strict=True):
        total = total + uav_hazard(cp, n, v, particles, detection)
    return pos(total, particles)
