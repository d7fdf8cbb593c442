"""From waypoint polylines to safe C1 Bezier chains: no-fly detours (RRT*) and chain fitting."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from planner import bezier
from planner.errors import NoFeasiblePathError
from planner.rrt import RrtParams, edge_is_valid, rrt, shortcut
from planner.safety import FlightRules, segment_samples
from planner.visibility import level_route, segments_clear

FloatArray = NDArray[np.float64]


def plan_leg(
    a: FloatArray, b: FloatArray, rules: FlightRules, params: RrtParams, rng: np.random.Generator
) -> FloatArray:
    """A short valid ``(k, 3)`` polyline from ``a`` to ``b``: straight if possible, else the shortest route
    through the corners round the no-fly zones (:func:`planner.visibility.level_route`: exact, deterministic
    and about a thousand times faster than RRT here), else the first RRT path, shortcut greedily (which pulls
    it taut round the cylinders). With ``params.star`` (the ``rrt_star`` baseline) RRT* is grown instead of
    the corner route."""

    def valid(p: FloatArray) -> NDArray[np.bool_]:
        return rules.valid_points(p)

    if params.star:
        if edge_is_valid(a, b, valid, params.edge_resolution_m):
            return np.vstack([a, b])
    elif bool(valid(np.vstack([a, b])).all()):
        route = level_route(a, b, rules)  # straight where the leg is clear (checked exactly)
        if route is not None:
            return route
    x_min, x_max, y_min, y_max = rules.extent_m
    lo = np.array([x_min, y_min, rules.alt_min_agl_m])
    hi = np.array([x_max, y_max, rules.alt_max_agl_m])
    alt = 0.5 * (a[2] + b[2])

    def sample(g: np.random.Generator) -> FloatArray:
        p = g.uniform(lo, hi)
        p[2] = alt  # detours stay at the leg's altitude: the shortest way round a cylinder is level
        return p

    result = rrt(a, b, sample, valid, params, rng)
    if result.path is None:
        kind = "RRT*" if params.star else "RRT"
        raise NoFeasiblePathError(
            f"no collision-free route from {a[:2].round(1).tolist()} to {b[:2].round(1).tolist()} m "
            f"within {params.max_iterations} {kind} iterations"
        )
    return shortcut(result.path, valid, params.edge_resolution_m)


def push_out_of_zones(points: FloatArray, rules: FlightRules) -> FloatArray:
    """Move points that lie in (or within the margin of) a no-fly cylinder radially out to the margin + 1 m."""
    p = np.array(points, dtype=np.float64)
    for c, r in zip(rules.centres_m, rules.radii_m, strict=True):
        d = p[:, :2] - c
        dist = np.linalg.norm(d, axis=1)
        inside = dist < r + rules.margin_m + 1.0
        direction = np.where(dist[:, None] > 1e-9, d / np.maximum(dist, 1e-9)[:, None], [1.0, 0.0])
        p[inside, :2] = c + direction[inside] * (r + rules.margin_m + 1.0)
    return p


def detour_polyline(points: FloatArray, rules: FlightRules, params: RrtParams, rng: np.random.Generator) -> FloatArray:
    """``points`` with every leg that crosses a no-fly zone (or leaves the area) replaced by a detour;
    intermediate points inside a zone's margin are first pushed out of it."""
    points = np.vstack([points[:1], push_out_of_zones(points[1:-1], rules), points[-1:]]) if len(points) > 2 else points
    straight = _clear_legs(points, rules) if not params.star else np.zeros(len(points) - 1, dtype=bool)
    out = [points[0]]
    for k, (a, b) in enumerate(zip(points[:-1], points[1:], strict=True)):
        if straight[k]:  # what plan_leg returns for it, all legs checked at once
            out.append(b)
            continue
        leg = plan_leg(a, b, rules, params, rng)
        out.extend(leg[1:])
    return np.asarray(out, dtype=np.float64)


def _clear_legs(points: FloatArray, rules: FlightRules) -> NDArray[np.bool_]:
    """``(k - 1,)`` whether each leg of ``points`` has valid ends and keeps clear of every zone (exactly)."""
    valid = rules.valid_points(points)
    return np.asarray(valid[:-1] & valid[1:] & segments_clear(points[:-1], points[1:], rules))


def subdivide(points: FloatArray, max_leg_m: float) -> FloatArray:
    """Insert evenly spaced points so that no leg is longer than ``max_leg_m`` (horizontally)."""
    out = [points[0]]
    for a, b in zip(points[:-1], points[1:], strict=True):
        n = max(1, int(np.ceil(np.linalg.norm(b[:2] - a[:2]) / max_leg_m)))
        for k in range(1, n + 1):
            out.append(a + (b - a) * k / n)
    return np.asarray(out)


def polyline_length_m(points: FloatArray) -> float:
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def fit_chain(points: FloatArray, rules: FlightRules, max_leg_m: float = 80.0) -> FloatArray:
    """A C1 chain through ``points`` (``(k, 3)``, valid legs) that keeps to ``rules``.

    Catmull-Rom tangents can swing a curve around a corner into a zone; where that happens the tangents of
    the offending segment's joints are shortened until the curve keeps clear (at zero tangent a segment is
    the straight leg itself, which is valid).
    """
    pts = subdivide(_dedupe(points), max_leg_m)
    cp = bezier.polyline_to_chain(pts)
    cp[:, 2] = np.clip(cp[:, 2], rules.alt_min_agl_m, rules.alt_max_agl_m)
    for _ in range(6):
        bad = _bad_segments(cp, rules)
        if not bad:
            return cp
        for k in bad:
            for j in (3 * k + 1, 3 * k + 2):  # shrink the handles next to the joints of segment k
                joint = cp[3 * k] if j == 3 * k + 1 else cp[3 * k + 3]
                cp[j] = joint + 0.5 * (cp[j] - joint)
            _restore_c1(cp, k)
    bad = _bad_segments(cp, rules)
    for k in bad:
        for j, joint in ((3 * k + 1, 3 * k), (3 * k + 2, 3 * k + 3)):
            cp[j] = cp[joint]
        _restore_c1(cp, k)
    return cp


def _restore_c1(cp: FloatArray, k: int) -> None:
    """Mirror the handles of segment ``k`` into its neighbours so every joint stays a midpoint."""
    n = bezier.n_segments(cp)
    if k > 0:
        cp[3 * k - 1] = 2 * cp[3 * k] - cp[3 * k + 1]
    if k < n - 1:
        cp[3 * k + 4] = 2 * cp[3 * k + 3] - cp[3 * k + 2]


def _bad_segments(cp: FloatArray, rules: FlightRules) -> list[int]:
    """The segments of ``cp`` with a sample (1 m apart) closer than half the margin to a zone, or outside."""
    seg, which, t = segment_samples(cp, step_m=1.0)
    dense = np.einsum("mi,mid->md", bezier.bernstein(t), seg[which])
    ok = rules.valid_points(dense, margin_m=0.5 * rules.margin_m)
    bad = np.zeros(len(seg), dtype=bool)
    bad[which[~ok]] = True
    joint_ok = rules.valid_points(cp[::3], margin_m=0.5 * rules.margin_m)  # a joint belongs to both its segments
    bad |= ~joint_ok[:-1] | ~joint_ok[1:]
    return [int(k) for k in np.flatnonzero(bad)]


def _dedupe(points: FloatArray) -> FloatArray:
    keep = np.concatenate([[True], np.linalg.norm(np.diff(points[:, :2], axis=0), axis=1) > 1e-6])
    keep[-1] = True
    return np.asarray(points[keep])
