"""Planar polygon helpers in the local metric frame (metres).

Polygons are ``(n, 2)`` arrays of vertices in order, without the closing repeat.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def _cross(o: FloatArray, a: FloatArray, b: FloatArray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def _on_segment(p: FloatArray, q: FloatArray, r: FloatArray) -> bool:
    return bool(min(p[0], r[0]) <= q[0] <= max(p[0], r[0]) and min(p[1], r[1]) <= q[1] <= max(p[1], r[1]))


def segments_intersect(p1: FloatArray, p2: FloatArray, q1: FloatArray, q2: FloatArray) -> bool:
    """True when closed segments ``p1-p2`` and ``q1-q2`` share at least one point."""
    d1, d2 = _cross(q1, q2, p1), _cross(q1, q2, p2)
    d3, d4 = _cross(p1, p2, q1), _cross(p1, p2, q2)
    if ((d1 > 0) != (d2 > 0)) and ((d3 > 0) != (d4 > 0)) and 0 not in (d1, d2, d3, d4):
        return True
    return (
        (d1 == 0 and _on_segment(q1, p1, q2))
        or (d2 == 0 and _on_segment(q1, p2, q2))
        or (d3 == 0 and _on_segment(p1, q1, p2))
        or (d4 == 0 and _on_segment(p1, q2, p2))
    )


def is_simple_polygon(vertices: FloatArray) -> bool:
    """True when no two non-adjacent edges of the closed polygon touch (no self-intersection)."""
    n = len(vertices)
    if n < 3:
        return False
    for i in range(n):
        a1, a2 = vertices[i], vertices[(i + 1) % n]
        for j in range(i + 1, n):
            if j == i or (j + 1) % n == i or j == (i + 1) % n:
                continue
            if segments_intersect(a1, a2, vertices[j], vertices[(j + 1) % n]):
                return False
    return abs(polygon_area_m2(vertices)) > 0.0


def polygon_area_m2(vertices: FloatArray) -> float:
    """Signed shoelace area; positive for counter-clockwise vertex order."""
    x, y = vertices[:, 0], vertices[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def points_in_polygon(points: FloatArray, vertices: FloatArray, boundary_tol_m: float = 1e-6) -> NDArray[np.bool_]:
    """Even-odd rule point-in-polygon, with points within ``boundary_tol_m`` of an edge counted inside.

    Parameters
    ----------
    points: ``(m, 2)`` query points, metres.
    vertices: ``(n, 2)`` polygon vertices, metres.
    """
    pts = np.atleast_2d(np.asarray(points, dtype=np.float64))
    x, y = pts[:, 0:1], pts[:, 1:2]
    a = vertices
    b = np.roll(vertices, -1, axis=0)
    ax, ay, bx, by = a[:, 0], a[:, 1], b[:, 0], b[:, 1]
    crosses = (ay > y) != (by > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_at = ax + (y - ay) * (bx - ax) / (by - ay)
    inside = np.logical_xor.reduce(crosses & (x < x_at), axis=1)
    return inside | (distance_to_boundary_m(pts, vertices) <= boundary_tol_m)


def distance_to_boundary_m(points: FloatArray, vertices: FloatArray) -> FloatArray:
    """Distance from each of ``(m, 2)`` points to the nearest polygon edge, metres."""
    pts = np.atleast_2d(points)[:, None, :]
    a = vertices[None, :, :]
    b = np.roll(vertices, -1, axis=0)[None, :, :]
    ab = b - a
    denom = np.maximum(np.sum(ab * ab, axis=2), 1e-18)
    t = np.clip(np.sum((pts - a) * ab, axis=2) / denom, 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.asarray(np.min(np.linalg.norm(pts - closest, axis=2), axis=1), dtype=np.float64)


def line_polygon_intervals(
    origin: FloatArray, direction: FloatArray, vertices: FloatArray
) -> list[tuple[float, float]]:
    """Parameter intervals ``[s0, s1]`` where the line ``origin + s * direction`` lies inside the polygon.

    ``direction`` must be a unit vector; ``s`` is then in metres. Intervals are sorted and disjoint.
    """
    a = vertices
    b = np.roll(vertices, -1, axis=0)
    normal = np.array([-direction[1], direction[0]])
    da = (a - origin) @ normal
    db = (b - origin) @ normal
    hits: list[float] = []
    for i in range(len(a)):
        if (da[i] > 0) != (db[i] > 0):
            t = da[i] / (da[i] - db[i])
            point = a[i] + t * (b[i] - a[i])
            hits.append(float((point - origin) @ direction))
    hits.sort()
    return [(hits[k], hits[k + 1]) for k in range(0, len(hits) - 1, 2)]
