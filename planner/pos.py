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
from functools import cached_property

import numpy as np
import torch
from numpy.typing import NDArray

from planner import chain as chain_ops
from planner.lost_person import WalkerTracks
from planner.params import DetectionModel
from planner.searcher import SearcherTrack

Tensor = torch.Tensor
F64 = torch.float64
REACH = 6.0  # footprint half-widths of soft edge beyond the footprint that are still looked at
FloatArray = NDArray[np.float64]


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

    def interval(self, t_s: FloatArray) -> tuple[NDArray[np.int64], FloatArray]:
        """Snapshot interval ``k`` of each time and the weight of snapshot ``k + 1`` (times clamped)."""
        return _interval(self.times_s, t_s)

    def near(self, xy_m: FloatArray, t_s: FloatArray, radius_m: FloatArray) -> tuple[NDArray[np.int64], ...]:
        """Pairs ``(m, i)``: particle ``i`` within ``radius_m[m]`` of point ``xy_m[m]`` at time ``t_s[m]``
        (:meth:`SnapshotIndex.near`)."""
        return self._snapshots.near(xy_m, t_s, radius_m)

    @cached_property
    def _snapshots(self) -> SnapshotIndex:
        return SnapshotIndex(self.times_s, self.positions_enu_m.numpy())

    def at_pairs(self, t_s: FloatArray, m: NDArray[np.int64], i: NDArray[np.int64]) -> Tensor:
        """``(P, 2)`` positions of particles ``i`` at the times ``t_s[m]``."""
        k, w = self.interval(t_s)
        k_t, w_t = torch.as_tensor(k[m]), torch.as_tensor(w[m])[:, None]
        p = self.positions_enu_m
        i_t = torch.as_tensor(i)
        if len(self.times_s) == 1:
            return p[0, i_t]
        return (1.0 - w_t) * p[k_t, i_t] + w_t * p[k_t + 1, i_t]


def make_particles(
    walkers: WalkerTracks,
    search_start_s: float,
    window_s: float,
    n_particles: int,
    searcher_tracks: tuple[SearcherTrack, ...],
    detection: DetectionModel,
    rng: np.random.Generator,
    inside_mass: float = 1.0,
    weights: FloatArray | None = None,
) -> Particles:
    """A random subset of ``n_particles`` walkers over ``[search start, search start + window_s]``, with the
    anticipated searchers' hazard on each (over the whole search, since a person found on foot is found).

    ``weights`` ``(n_walkers,)``: the walkers' belief (e.g. :func:`planner.belief_update.observed_belief`);
    the subset keeps their proportions, renormalised to ``inside_mass``. ``None`` or equal weights: each
    particle ``inside_mass / n`` (the prior). ``search_start_s`` may be any later plan time (since the LKP):
    particle times, and the searcher tracks' times, are then since it."""
    pick = np.sort(rng.choice(walkers.n_walkers, size=min(n_particles, walkers.n_walkers), replace=False))
    times = walkers.times_s
    keep = (times >= search_start_s - 1e-9) & (times <= search_start_s + window_s + 1e-9)
    idx = np.flatnonzero(keep)
    lo = max(int(idx[0]) - 1, 0) if len(idx) else int(np.searchsorted(times, search_start_s)) - 1
    hi = min(int(idx[-1]) + 2, len(times)) if len(idx) else lo + 2
    positions = walkers.positions_enu_m[max(lo, 0) : hi, pick].astype(np.float64)
    hazard = searcher_hazard(walkers, pick, search_start_s, searcher_tracks, detection)
    weight = _subset_weights(weights, pick, inside_mass)
    return Particles(
        times[max(lo, 0) : hi] - search_start_s,
        torch.tensor(positions),
        torch.tensor(weight),
        torch.tensor(hazard),
    )


def _subset_weights(weights: FloatArray | None, pick: NDArray[np.int64], inside_mass: float) -> FloatArray:
    if weights is None or np.all(weights[pick] == weights[pick][0]):
        return np.full(len(pick), inside_mass / len(pick))
    w = np.asarray(weights, dtype=np.float64)[pick]
    total = float(w.sum())
    if total <= 0:  # the belief put no mass on this subset: nothing to find, nothing to gain
        return np.zeros(len(pick))
    return inside_mass * w / total


def hedge_tracks(
    walkers: WalkerTracks, lkp_enu_m: FloatArray, fraction: float, rng: np.random.Generator
) -> WalkerTracks:
    """The walkers with a random ``fraction`` of them each turned about the LKP by a uniform random angle.

    Keeps the model's distances from the LKP and its movement over time, but only ``1 - fraction`` of its
    preferred directions: a plan should not bet everything on one model's valleys or ridges (the POS
    counterpart of the risk planner's isotropic heatmap mixture, ``planner.context.planning_heatmap``).
    """
    n = walkers.n_walkers
    turned = rng.random(n) < fraction
    if fraction <= 0 or not turned.any():
        return walkers
    angle = rng.uniform(0.0, 2.0 * np.pi, int(turned.sum()))
    c, s = np.cos(angle).astype(np.float32), np.sin(angle).astype(np.float32)
    positions = walkers.positions_enu_m.copy()
    rel = positions[:, turned] - np.asarray(lkp_enu_m, dtype=np.float32)
    positions[:, turned, 0] = lkp_enu_m[0] + c * rel[..., 0] - s * rel[..., 1]
    positions[:, turned, 1] = lkp_enu_m[1] + s * rel[..., 0] + c * rel[..., 1]
    return WalkerTracks(walkers.times_s, positions, walkers.model_name)


def searcher_hazard(
    walkers: WalkerTracks,
    pick: NDArray[np.int64],
    search_start_s: float,
    tracks: tuple[SearcherTrack, ...],
    detection: DetectionModel,
    step_m: float = 5.0,
) -> FloatArray:
    """``(len(pick),)`` hazard the searchers accumulate: ``-ln(1 - p)`` per pass within ``searcher_radius_m``,
    a pass being one crossing of the searcher's disc (counted along the track as for the UAVs).

    Each track is resampled every ``step_m``; only the particles the snapshot index
    (:class:`SnapshotIndex`) finds near each step are measured, exactly (the same sum as measuring every
    particle at every step)."""
    hazard = np.zeros(len(pick))
    if not tracks or len(pick) == 0:
        return hazard
    r = detection.searcher_radius_m
    per_m = -math.log1p(-detection.searcher_p) / (2.0 * r)
    index = SnapshotIndex(walkers.times_s, np.ascontiguousarray(walkers.positions_enu_m[:, pick]))
    for track in tracks:
        xy, t = _resample(track.positions_enu_m, track.times_s, step_m)
        if len(t) < 2:
            continue
        ds = np.linalg.norm(np.diff(xy, axis=0), axis=1)
        mid, tm = 0.5 * (xy[1:] + xy[:-1]), search_start_s + 0.5 * (t[1:] + t[:-1])
        m, i = index.near(mid, tm, np.full(len(tm), r))
        hazard += np.bincount(i, weights=per_m * ds[m], minlength=len(pick))
    return hazard


class SnapshotIndex:
    """Walker positions ``(n_times, n, 2)`` at ``times_s``, linear between snapshots (clamped at the ends).

    For each snapshot interval the walkers are binned on a square grid by their position at the interval's
    midpoint (:class:`_CellGrid`, built when first needed, its cells a quarter of the radii first asked for): a
    walker within ``r`` of a point at any time of the interval lies, at the midpoint, within ``r`` plus half the
    farthest any walker moves in the interval, so only the cells that disc touches are looked at."""

    def __init__(self, times_s: FloatArray, positions_enu_m: NDArray[np.floating]) -> None:
        self.times_s = times_s
        self.positions = positions_enu_m
        self._grids: dict[tuple[int, int], _CellGrid] = {}

    def near(self, xy_m: FloatArray, t_s: FloatArray, radius_m: FloatArray) -> tuple[NDArray[np.int64], ...]:
        """Pairs ``(m, i)``: walker ``i`` within ``radius_m[m]`` of ``xy_m[m]`` at ``t_s[m]`` (exactly, each
        walker where it is at that time)."""
        k, w = _interval(self.times_s, t_s)
        ms, iss = [], []
        for j in np.unique(k):
            rows = np.flatnonzero(k == j)
            xy, r = xy_m[rows], radius_m[rows]
            grid = self._grid(int(j), r)
            m, i = grid.candidates(xy, r)
            rel = grid.a[i] + w[rows][m, None] * grid.d[i] - xy[m]
            keep = np.einsum("pk,pk->p", rel, rel) <= r[m] ** 2
            ms.append(rows[m[keep]])
            iss.append(i[keep])
        if not ms:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        return np.concatenate(ms), np.concatenate(iss)

    def _grid(self, k: int, radius_m: FloatArray) -> _CellGrid:
        """Interval ``k``'s grid with cells of about a quarter of ``radius_m`` (a power of two in metres)."""
        level = int(np.floor(np.log2(max(float(np.median(radius_m)) / 4.0, 0.25))))
        if (k, level) not in self._grids:
            a = self.positions[k].astype(np.float64)
            b = self.positions[min(k + 1, len(self.positions) - 1)].astype(np.float64)
            self._grids[(k, level)] = _CellGrid.build(a, b, 2.0**level)
        return self._grids[(k, level)]


@dataclass(frozen=True)
class _CellGrid:
    """Walkers binned by their midpoint position in one snapshot interval (``a`` at its start, ``a + d`` at its
    end) on square cells of ``cell_m``: ``order`` lists the walkers by cell ``x n_y + y`` (``cell_id``, sorted),
    so a run of cells ``y0 .. y1`` in one column ``x`` is one slice. ``reach_m``: half the farthest a walker moves
    in the interval."""

    a: FloatArray
    d: FloatArray
    origin_m: FloatArray
    cell_m: float
    n_y: int
    order: NDArray[np.int64]
    cell_id: NDArray[np.int64]
    reach_m: float

    @classmethod
    def build(cls, a: FloatArray, b: FloatArray, cell_m: float) -> _CellGrid:
        mid = 0.5 * (a + b)
        lo = mid.min(axis=0) if len(mid) else np.zeros(2)
        span = (mid.max(axis=0) - lo) if len(mid) else np.zeros(2)
        cell_m = max(cell_m, float(span.max()) / 2**24)  # cell ids stay well inside int64
        n_y = int(span[1] // cell_m) + 1
        cell = np.floor((mid - lo) / cell_m).astype(np.int64)
        ids = cell[:, 0] * n_y + np.minimum(cell[:, 1], n_y - 1)
        order = np.argsort(ids, kind="stable")
        reach = 0.5 * float(np.linalg.norm(b - a, axis=1).max()) if len(a) else 0.0
        return cls(a, b - a, lo, cell_m, n_y, order, ids[order], reach)

    def candidates(self, xy_m: FloatArray, radius_m: FloatArray) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Pairs ``(m, i)`` of every walker in the cells that the disc of radius ``radius_m[m] + reach_m`` round
        ``xy_m[m]`` touches (a superset of those within ``radius_m[m]`` at any time of the interval)."""
        c, (ox, oy) = self.cell_m, self.origin_m
        r = radius_m + self.reach_m
        x_lo = np.floor((xy_m[:, 0] - r - ox) / c).astype(np.int64)
        n_cols = np.floor((xy_m[:, 0] + r - ox) / c).astype(np.int64) - x_lo + 1
        m_col = np.repeat(np.arange(len(xy_m)), n_cols)
        x = x_lo[m_col] + _ranks(n_cols)
        px, py, rc = xy_m[m_col, 0] - ox, xy_m[m_col, 1] - oy, r[m_col]
        dx = np.maximum(np.maximum(x * c - px, px - (x + 1) * c), 0.0)  # from the point to the column
        half_y = np.sqrt(np.maximum(rc**2 - dx**2, 0.0))
        y_lo = np.clip(np.floor((py - half_y) / c).astype(np.int64), 0, self.n_y - 1)
        y_hi = np.floor((py + half_y) / c).astype(np.int64)
        ok = (x >= 0) & (y_hi >= 0) & (py - half_y < self.n_y * c)
        y_hi = np.clip(y_hi, 0, self.n_y - 1)
        first = np.searchsorted(self.cell_id, x * self.n_y + y_lo, side="left")
        length = np.where(ok, np.searchsorted(self.cell_id, x * self.n_y + y_hi, side="right") - first, 0)
        return np.repeat(m_col, length), self.order[np.repeat(first, length) + _ranks(length)]


def _ranks(counts: NDArray[np.int64]) -> NDArray[np.int64]:
    """``0 .. c - 1`` for each count ``c``, concatenated."""
    total = int(counts.sum())
    return np.arange(total, dtype=np.int64) - np.repeat(np.cumsum(counts) - counts, counts)


def _interval(times_s: FloatArray, t_s: FloatArray) -> tuple[NDArray[np.int64], FloatArray]:
    """Snapshot interval ``k`` of each time (clamped to the snapshots) and the weight of snapshot ``k + 1``."""
    if len(times_s) == 1:
        return np.zeros(len(t_s), dtype=np.int64), np.zeros(len(t_s))
    t = np.clip(t_s, times_s[0], times_s[-1])
    k = np.clip(np.searchsorted(times_s, t, side="right") - 1, 0, len(times_s) - 2)
    return k, (t - times_s[k]) / (times_s[k + 1] - times_s[k])


def _resample(xy: FloatArray, t: FloatArray, step_m: float) -> tuple[FloatArray, FloatArray]:
    if len(xy) < 2:
        return xy, t
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
    grid = np.linspace(0.0, s[-1], max(int(np.ceil(s[-1] / step_m)) + 1, 2))
    return np.column_stack([np.interp(grid, s, xy[:, 0]), np.interp(grid, s, xy[:, 1])]), np.interp(grid, s, t)


def uav_hazard(
    control_points: Tensor, counts: Tensor, speed_m_s: float, particles: Particles, detection: DetectionModel
) -> Tensor:
    """``(n,)`` hazard one UAV path adds to every particle (differentiable in ``control_points``). Only the
    particles near each sample are looked at (beyond ``REACH`` footprint half-widths a sample adds < 0.3 %)."""
    pts, ds = chain_ops.sample(control_points, counts)
    heading = chain_ops.tangent_xy(control_points, counts)
    t_s = ((torch.cumsum(ds, 0) - 0.5 * ds) / speed_m_s).detach().numpy()
    h = torch.clamp(pts[:, 2], min=1e-3)
    half = h * detection.half_tan  # (M,)
    reach = (half * math.sqrt(2.0) * (1.0 + REACH * detection.edge_softness)).detach().numpy()
    xy = pts[:, :2].detach().numpy()
    m, i = particles.near(xy, t_s, reach)
    m_t, i_t = torch.as_tensor(m), torch.as_tensor(i)
    rel = particles.at_pairs(t_s, m, i) - pts[m_t, :2]  # (P, 2)
    hd = heading[m_t]
    along = torch.abs(torch.sum(rel * hd, dim=1))
    cross = torch.abs(rel[:, 0] * hd[:, 1] - rel[:, 1] * hd[:, 0])
    half_p = half[m_t]
    soft = detection.edge_softness * half_p
    inside = torch.sigmoid((half_p - along) / soft) * torch.sigmoid((half_p - cross) / soft)
    rate = detection.pass_hazard(h) * ds / (2.0 * half)  # (M,)
    return torch.zeros(particles.n, dtype=F64).index_add(0, i_t, inside * rate[m_t])


def found_share(hazard: Tensor, particles: Particles) -> Tensor:
    """``(n,)`` each particle's share of POS, ``w_i (1 - exp(-(Lambda_i^searchers + hazard_i)))``."""
    return particles.weight * -torch.expm1(-(particles.searcher_hazard + hazard))


def pos(hazard: Tensor, particles: Particles) -> Tensor:
    """``sum_i w_i (1 - exp(-(Lambda_i^searchers + hazard_i)))``."""
    return torch.sum(found_share(hazard, particles))


def team_hazard(
    control_points: list[Tensor],
    counts: list[Tensor],
    speeds_m_s: list[float],
    particles: Particles,
    detection: DetectionModel,
) -> Tensor:
    """``(n,)`` hazard the whole team's paths add to every particle."""
    total = torch.zeros(particles.n, dtype=F64)
    for cp, n, v in zip(control_points, counts, speeds_m_s, strict=True):
        total = total + uav_hazard(cp, n, v, particles, detection)
    return total


def plan_pos(
    control_points: list[Tensor],
    counts: list[Tensor],
    speeds_m_s: list[float],
    particles: Particles,
    detection: DetectionModel,
) -> Tensor:
    """POS of the whole team (searchers included)."""
    return pos(team_hazard(control_points, counts, speeds_m_s, particles, detection), particles)
