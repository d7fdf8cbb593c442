"""Waypoints for a planned curve: straight legs within tolerance of it and clear of the terrain.

Autopilots fly straight legs between waypoints (PX4 and ArduPilot both; neither flies our Bezier chains),
so a path becomes as few waypoints as keep every leg

- within ``lateral_tolerance_m`` (horizontal) of the planned curve,
- within ``vertical_tolerance_m`` of its planned height,
- at least ``min_clearance_m`` and at most ``max_alt_agl_m`` above the DEM, sampled every quarter cell,
- outside every keep-out circle (no-fly zones).

The planned curve comes in as a dense polyline ``[x_enu_m, y_enu_m, alt_agl_m]``; it is densified to at most
half a DEM cell (:func:`reference_curve`), with the height above terrain interpolated linearly along it, so
its AMSL height follows the DEM. Where terrain rises between two such samples enough that the straight chord
would pass below the clearance, both samples are raised by the deficit (QGroundControl's terrain-following
rule: points go up), within the vertical tolerance; likewise lowered where the ground falls away so far
between samples that the chord would pass above the ceiling. Waypoints are then chosen greedily
(:func:`select_waypoints`): from each kept sample, the farthest later sample whose leg passes every check,
found by doubling then bisection. Every accepted leg is checked in full, so the result is valid even though
validity is not monotone in the leg's end; the search is ``O(n_legs log(leg length))`` leg checks.

Two leg models: ``follows_terrain=False`` (frames GLOBAL_INT / GLOBAL_RELATIVE_ALT_INT) is a straight line in
AMSL height between the waypoints; ``follows_terrain=True`` (ArduPilot terrain frame) keeps a height above
terrain interpolated between the waypoints' AGL heights.

Why the lateral check on the curve samples alone suffices: between two samples the reference is a straight
chord, and the distance from a chord to a straight leg is largest at the chord's ends; and since the curve
runs continuously from the leg's start to its end inside the tolerance tube, every point of the leg has a
curve point within the tolerance too (intermediate values of the projection), so the check is the symmetric
(Hausdorff) one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from gcs.errors import MissionError
from planner.terrain import Terrain

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

_EPS_M = 1e-6
_LIFT_MARGIN_M = 1e-3


@dataclass(frozen=True, slots=True)
class LegLimits:
    """What every straight leg must satisfy.

    keep_out_circles_m: ``(k, 3)`` rows ``[x_enu_m, y_enu_m, radius_m]`` legs must not enter.
    follows_terrain: True for a terrain-frame mission (AGL interpolated along each leg).
    """

    lateral_tolerance_m: float
    vertical_tolerance_m: float
    min_clearance_m: float
    max_alt_agl_m: float
    keep_out_circles_m: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    follows_terrain: bool = False

    def __post_init__(self) -> None:
        circles = np.asarray(self.keep_out_circles_m, dtype=np.float64).reshape(-1, 3)
        object.__setattr__(self, "keep_out_circles_m", circles)
        for name in ("lateral_tolerance_m", "vertical_tolerance_m", "min_clearance_m", "max_alt_agl_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be > 0 m, got {value!r} m")
        if self.min_clearance_m >= self.max_alt_agl_m:
            raise ValueError(
                f"min_clearance_m ({self.min_clearance_m} m) must be below max_alt_agl_m ({self.max_alt_agl_m} m)"
            )


@dataclass(frozen=True, slots=True)
class ReferenceCurve:
    """The planned curve, densified: ``(n, 2)`` positions and ``(n,)`` per-sample values.

    alt_agl_m: reference height above the DEM: planned, moved inside the limits by at most the caller's slack.
    planned_amsl_m: DEM + planned AGL (DEM datum), as planned.
    alt_amsl_m: reference height straight legs follow: DEM + ``alt_agl_m``, raised by ``lift_m`` where the
    terrain rises between samples.
    terrain_amsl_m: DEM height under each sample. lift_m: the adjustment (+ raised, - lowered).
    length_m: cumulative horizontal arc length.
    """

    positions_enu_m: FloatArray
    alt_agl_m: FloatArray
    planned_amsl_m: FloatArray
    alt_amsl_m: FloatArray
    terrain_amsl_m: FloatArray
    lift_m: FloatArray
    length_m: FloatArray

    def __len__(self) -> int:
        return len(self.positions_enu_m)

    @property
    def total_length_m(self) -> float:
        return float(self.length_m[-1])


def sample_step_m(terrain: Terrain) -> float:
    """Spacing of the terrain samples taken along every leg: a quarter DEM cell."""
    return terrain.grid.resolution_m / 4.0


def densify(points: FloatArray, spacing_m: float) -> FloatArray:
    """Insert points along each segment of ``(n, D)`` ``points`` (first two columns horizontal) so that no
    horizontal step exceeds ``spacing_m``; original vertices are kept; values interpolate linearly."""
    p = np.asarray(points, dtype=np.float64)
    steps = np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1)
    per_seg = np.maximum(np.ceil(steps / spacing_m).astype(np.int64), 1)
    seg = np.repeat(np.arange(len(steps)), per_seg)
    start = np.repeat(np.cumsum(per_seg) - per_seg, per_seg)
    t = (np.arange(int(per_seg.sum())) - start) / per_seg[seg]
    out = p[seg] + t[:, None] * (p[seg + 1] - p[seg])
    return np.vstack([out, p[-1:]])


def point_segment_distance(points: FloatArray, a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Horizontal distance of ``(k, 2)`` points to segment ``a``-``b`` and the clamped projection ``t`` in [0, 1]."""
    ab = b - a
    denom = float(ab @ ab)
    t = np.zeros(len(points)) if denom <= 0 else np.clip(((points - a) @ ab) / denom, 0.0, 1.0)
    d = np.linalg.norm(points - (a + t[:, None] * ab), axis=1)
    return d, t


def keep_out_clearance_m(a: FloatArray, b: FloatArray, circles_m: FloatArray) -> float:
    """Smallest distance from segment ``a``-``b`` to the edge of any ``(k, 3)`` circle; negative inside one."""
    if len(circles_m) == 0:
        return math.inf
    d, _ = point_segment_distance(circles_m[:, :2], a, b)
    return float(np.min(d - circles_m[:, 2]))


def centre_line_crossings(a_enu_m: FloatArray, b_enu_m: FloatArray, terrain: Terrain) -> FloatArray:
    """Parameters ``s`` in (0, 1) where the segment crosses a line through DEM cell centres.

    The bilinear DEM bends only there (between them it is a quadratic along the segment), so a ridge or a
    valley floor on a cell-centre line is sampled exactly, whatever the sample spacing.
    """
    g = terrain.grid
    out = []
    for axis, origin in ((0, g.x0_m), (1, g.y0_m)):
        lo, hi = sorted((float(a_enu_m[axis]), float(b_enu_m[axis])))
        if hi - lo <= 0:
            continue
        k = np.arange(
            math.ceil((lo - origin) / g.resolution_m - 0.5), math.floor((hi - origin) / g.resolution_m - 0.5) + 1
        )
        centres = origin + (k + 0.5) * g.resolution_m
        out.append((centres - a_enu_m[axis]) / (b_enu_m[axis] - a_enu_m[axis]))
    s = np.concatenate(out) if out else np.zeros(0)
    return np.asarray(s[(s > 0) & (s < 1)], dtype=np.float64)


def leg_profile(
    a_enu_m: FloatArray,
    b_enu_m: FloatArray,
    a_alt_m: float,
    b_alt_m: float,
    terrain: Terrain,
    follows_terrain: bool,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Samples along one leg: ``(positions (m, 2), alt_amsl_m (m,), terrain_amsl_m (m,))``, every quarter
    cell and at every crossing of a cell-centre line (:func:`centre_line_crossings`).

    ``a_alt_m``/``b_alt_m`` are AMSL heights (DEM datum) for a straight leg, AGL heights when it follows terrain.
    """
    length = float(np.linalg.norm(b_enu_m - a_enu_m))
    m = max(int(math.ceil(length / sample_step_m(terrain))), 1) + 1
    s = np.union1d(np.linspace(0.0, 1.0, m), centre_line_crossings(a_enu_m, b_enu_m, terrain))
    pos = a_enu_m + s[:, None] * (b_enu_m - a_enu_m)
    ground = terrain.elevation_at(pos)
    alt = a_alt_m + s * (b_alt_m - a_alt_m)
    return pos, (ground + alt if follows_terrain else alt), ground


def reference_curve(
    polyline_agl: FloatArray,
    terrain: Terrain,
    limits: LegLimits,
    uav_id: str,
    spacing_m: float | None = None,
    planned_slack_m: float = 0.0,
) -> ReferenceCurve:
    """Validate and densify a planned ``(n, 3)`` ``[x_enu_m, y_enu_m, alt_agl_m]`` polyline (see module doc).

    ``planned_slack_m``: planned heights may lie this far outside ``limits`` (the caller's safety margin);
    the reference is moved inside by at most that much. Raises :class:`MissionError` naming ``uav_id`` for
    NaN, points outside the DEM, a planned height outside ``[min_clearance_m, max_alt_agl_m]`` (widened by
    the slack), a path into a keep-out circle, or terrain the lift cannot clear.
    """
    p = np.asarray(polyline_agl, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2:
        raise MissionError(uav_id, f"path must be (n >= 2, 3) [x_enu_m, y_enu_m, alt_agl_m], got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        k = int(np.argmin(np.all(np.isfinite(p), axis=1)))
        raise MissionError(uav_id, f"path vertex {k} has NaN or infinite coordinates: {p[k].tolist()}")
    keep = np.concatenate([[True], np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1) > _EPS_M])
    p = p[keep]
    if len(p) < 2:
        raise MissionError(uav_id, "path has no horizontal extent (all vertices at one place)")
    spacing = min(spacing_m or 2.0, terrain.grid.resolution_m / 2.0)  # chords of at most half a cell
    dense = densify(p, spacing)
    _check_inside_dem(dense[:, :2], terrain, uav_id)
    pos, agl = dense[:, :2], dense[:, 2]
    _check_planned_heights(
        pos, agl, limits.min_clearance_m - planned_slack_m, limits.max_alt_agl_m + planned_slack_m, uav_id
    )
    _check_keep_out(pos, limits, uav_id)
    ground = terrain.elevation_at(pos)
    planned = ground + agl
    agl_ref = np.clip(agl, limits.min_clearance_m, limits.max_alt_agl_m)
    ref = ground + agl_ref
    lift = np.zeros(len(pos)) if limits.follows_terrain else _chord_lifts(pos, ref, terrain, limits, uav_id)
    length = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pos, axis=0), axis=1))])
    return ReferenceCurve(pos, agl_ref, planned, ref + lift, ground, lift, length)


def _check_inside_dem(pos: FloatArray, terrain: Terrain, uav_id: str) -> None:
    inside = terrain.grid.contains(pos)
    if not np.all(inside):
        k = int(np.argmin(inside))
        raise MissionError(
            uav_id,
            f"path leaves the DEM at [{pos[k, 0]:.1f}, {pos[k, 1]:.1f}] m (DEM covers x, y in "
            f"{terrain.grid.extent_m} m); terrain clearance cannot be checked there",
        )


def _check_planned_heights(pos: FloatArray, agl: FloatArray, low_m: float, high_m: float, uav_id: str) -> None:
    low = agl < low_m - _EPS_M
    high = agl > high_m + _EPS_M
    for bad, what in ((low, f"below the minimum clearance {low_m:g} m"), (high, f"above the maximum {high_m:g} m AGL")):
        if np.any(bad):
            k = int(np.argmax(bad))
            raise MissionError(
                uav_id, f"planned height {agl[k]:.2f} m AGL at [{pos[k, 0]:.1f}, {pos[k, 1]:.1f}] m is {what}"
            )


def _check_keep_out(pos: FloatArray, limits: LegLimits, uav_id: str) -> None:
    a, ab = pos[:-1], np.diff(pos, axis=0)
    denom = np.maximum(np.sum(ab * ab, axis=1), 1e-18)
    for cx, cy, r in limits.keep_out_circles_m:
        centre = np.array([cx, cy])
        t = np.clip(np.sum((centre - a) * ab, axis=1) / denom, 0.0, 1.0)
        d = np.linalg.norm(a + t[:, None] * ab - centre, axis=1)
        if np.any(d <= r):
            k = int(np.argmax(d <= r))
            raise MissionError(
                uav_id,
                f"planned path enters the no-fly circle at [{cx:.1f}, {cy:.1f}] m (radius {r} m) near "
                f"[{pos[k, 0]:.1f}, {pos[k, 1]:.1f}] m, {d[k]:.1f} m from its centre",
            )


def _chord_lifts(pos: FloatArray, planned: FloatArray, terrain: Terrain, limits: LegLimits, uav_id: str) -> FloatArray:
    """Per-sample height adjustment (m, + up) so every straight chord between neighbours keeps the clearance
    (raise: QGC's rule) and the ceiling (lower), each within the vertical tolerance."""
    a, b = pos[:-1], pos[1:]
    s = _chord_parameters(a, b, terrain)
    sub = a[:, None, :] + s[:, :, None] * (b - a)[:, None, :]
    ground = terrain.elevation_at(sub.reshape(-1, 2)).reshape(s.shape)
    alt = planned[:-1, None] + s * (planned[1:] - planned[:-1])[:, None]
    agl = alt - ground
    deficit = np.maximum(limits.min_clearance_m - agl.min(axis=1), 0.0)
    deficit = np.where(deficit > 0, deficit + _LIFT_MARGIN_M, 0.0)
    excess = np.maximum(agl.max(axis=1) - limits.max_alt_agl_m, 0.0)
    excess = np.where(excess > 0, excess + _LIFT_MARGIN_M, 0.0)
    lift, sink = _per_sample(deficit), _per_sample(excess)
    both = (lift > 0) & (sink > 0)
    if np.any(both):
        k = int(np.argmax(both))
        raise MissionError(uav_id, f"near [{pos[k, 0]:.1f}, {pos[k, 1]:.1f}] m no straight chord keeps both "
                           f"{limits.min_clearance_m} m clearance and {limits.max_alt_agl_m} m AGL")  # fmt: skip
    adjust = lift - sink
    if np.any(np.abs(adjust) > limits.vertical_tolerance_m):
        k = int(np.argmax(np.abs(adjust)))
        what = "rises" if adjust[k] > 0 else "drops"
        limit = f"{limits.min_clearance_m} m clearance" if adjust[k] > 0 else f"{limits.max_alt_agl_m} m AGL"
        raise MissionError(
            uav_id,
            f"terrain {what} {abs(adjust[k]):.2f} m {'above' if adjust[k] > 0 else 'below'} the planned chord near "
            f"[{pos[k, 0]:.1f}, {pos[k, 1]:.1f}] m: keeping {limit} needs more than the vertical tolerance "
            f"{limits.vertical_tolerance_m} m",
        )
    return adjust


def _per_sample(per_chord: FloatArray) -> FloatArray:
    """Move both ends of each chord by its amount (a chord moves with its ends): the max per sample."""
    out = np.zeros(len(per_chord) + 1)
    out[:-1] = per_chord
    out[1:] = np.maximum(out[1:], per_chord)
    return out


def _chord_parameters(a: FloatArray, b: FloatArray, terrain: Terrain) -> FloatArray:
    """``(n_chords, k)`` sample parameters for chords of at most half a cell: quarter cells, plus the (at
    most one per axis) crossing of a cell-centre line; a chord without a crossing repeats its start."""
    g = terrain.grid
    q = max(int(math.ceil(float(np.max(np.linalg.norm(b - a, axis=1))) / sample_step_m(terrain))), 1)
    cols = [np.broadcast_to(np.linspace(0.0, 1.0, q + 1), (len(a), q + 1))]
    for axis, origin in ((0, g.x0_m), (1, g.y0_m)):
        ka = np.floor((a[:, axis] - origin) / g.resolution_m - 0.5)
        kb = np.floor((b[:, axis] - origin) / g.resolution_m - 0.5)
        centre = origin + (np.maximum(ka, kb) + 0.5) * g.resolution_m
        with np.errstate(divide="ignore", invalid="ignore"):
            sc = (centre - a[:, axis]) / (b[:, axis] - a[:, axis])
        cols.append(np.where((ka != kb) & (sc > 0) & (sc < 1), sc, 0.0)[:, None])
    return np.hstack(cols)


def leg_violation(curve: ReferenceCurve, i: int, j: int, terrain: Terrain, limits: LegLimits) -> str | None:
    """Why the straight leg from curve sample ``i`` to ``j`` (> i) is not acceptable, or None when it is."""
    pos = curve.positions_enu_m
    a, b = pos[i], pos[j]
    d, t = point_segment_distance(pos[i : j + 1], a, b)
    if float(d.max()) > limits.lateral_tolerance_m:
        return f"strays {float(d.max()):.2f} m from the planned curve (tolerance {limits.lateral_tolerance_m} m)"
    if limits.follows_terrain:
        agl_a, agl_b = curve.alt_agl_m[i], curve.alt_agl_m[j]
        at = terrain.elevation_at(a + t[:, None] * (b - a)) + agl_a + t * (agl_b - agl_a)
        _, alt, ground = leg_profile(a, b, agl_a, agl_b, terrain, True)
    else:
        za, zb = curve.alt_amsl_m[i], curve.alt_amsl_m[j]
        at = za + t * (zb - za)
        _, alt, ground = leg_profile(a, b, za, zb, terrain, False)
    dz = float(np.max(np.abs(at - curve.alt_amsl_m[i : j + 1])))
    if dz > limits.vertical_tolerance_m:
        return f"departs {dz:.2f} m vertically from the planned height (tolerance {limits.vertical_tolerance_m} m)"
    agl = alt - ground
    if float(agl.min()) < limits.min_clearance_m:
        return f"passes {float(agl.min()):.2f} m above the terrain (minimum clearance {limits.min_clearance_m} m)"
    if float(agl.max()) > limits.max_alt_agl_m:
        return f"rises to {float(agl.max()):.2f} m above the terrain (maximum {limits.max_alt_agl_m} m AGL)"
    if keep_out_clearance_m(a, b, limits.keep_out_circles_m) <= 0:
        return "crosses a no-fly circle"
    return None


def select_waypoints(curve: ReferenceCurve, terrain: Terrain, limits: LegLimits, uav_id: str) -> IntArray:
    """Indices into ``curve`` of the waypoints, first and last sample included (greedy, see module doc)."""
    n = len(curve)

    def ok(i: int, j: int) -> bool:
        return leg_violation(curve, i, j, terrain, limits) is None

    keep = [0]
    i = 0
    while i < n - 1:
        reason = leg_violation(curve, i, i + 1, terrain, limits)
        if reason is not None:
            x, y = curve.positions_enu_m[i]
            raise MissionError(uav_id, f"no valid leg from [{x:.1f}, {y:.1f}] m even to the next sample: it {reason}")
        good, bad, step = i + 1, -1, 1
        while good < n - 1:
            step *= 2
            cand = min(i + step, n - 1)
            if not ok(i, cand):
                bad = cand
                break
            good = cand
        if bad > 0:
            while bad - good > 1:
                mid = (good + bad) // 2
                if ok(i, mid):
                    good = mid
                else:
                    bad = mid
        keep.append(good)
        i = good
    return np.asarray(keep, dtype=np.int64)


def fixed_spacing_waypoints(curve: ReferenceCurve, spacing_m: float) -> IntArray:
    """The naive alternative: a waypoint about every ``spacing_m`` of arc length (for comparison)."""
    n_legs = max(int(math.ceil(curve.total_length_m / spacing_m)), 1)
    targets = np.linspace(0.0, curve.total_length_m, n_legs + 1)
    idx = np.searchsorted(curve.length_m, targets).clip(0, len(curve) - 1)
    return np.unique(np.concatenate([[0], idx, [len(curve) - 1]])).astype(np.int64)


def first_violation(
    curve: ReferenceCurve, indices: IntArray, terrain: Terrain, limits: LegLimits
) -> tuple[int, str] | None:
    """``(leg number, reason)`` of the first leg between consecutive ``indices`` that fails, or None."""
    for k in range(len(indices) - 1):
        reason = leg_violation(curve, int(indices[k]), int(indices[k + 1]), terrain, limits)
        if reason is not None:
            return k, reason
    return None
