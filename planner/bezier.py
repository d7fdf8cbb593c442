"""Chains of cubic Bezier segments (numpy side; the optimiser has its own torch twin).

A chain of ``n_seg`` segments is stored as its control polygon, ``(3 * n_seg + 1, D)``: segment ``k`` uses
rows ``3k .. 3k + 3``, and consecutive segments share the joint row ``3k``. The chain is C1 when every
joint is the midpoint of its neighbours, ``P[3k] = (P[3k - 1] + P[3k + 1]) / 2``. UAV paths use ``D = 3``
with columns ``[x_enu_m, y_enu_m, alt_agl_m]`` (height above the terrain, not above sea level).

B_k(t) = (1-t)^3 P0 + 3 (1-t)^2 t P1 + 3 (1-t) t^2 P2 + t^3 P3, t in [0, 1].
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from planner.errors import require

FloatArray = NDArray[np.float64]

# 16-node Gauss-Legendre rule on [0, 1] for arc length.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(16)
GL_NODES = 0.5 * (_GL_X + 1.0)
GL_WEIGHTS = 0.5 * _GL_W


def n_segments(control_points: FloatArray) -> int:
    n = len(control_points)
    require(n >= 4 and (n - 1) % 3 == 0, "control_points", f"needs 3 * n_seg + 1 rows, got {n}")
    return (n - 1) // 3


def segments(control_points: FloatArray) -> FloatArray:
    """``(n_seg, 4, D)`` view of each segment's four control points."""
    n = n_segments(control_points)
    idx = 3 * np.arange(n)[:, None] + np.arange(4)[None, :]
    return np.asarray(control_points[idx])


def bernstein(t: FloatArray) -> FloatArray:
    """``(m, 4)`` cubic Bernstein basis at parameters ``t`` in [0, 1]."""
    t = np.asarray(t, dtype=np.float64)[:, None]
    s = 1.0 - t
    return np.concatenate([s**3, 3 * s * s * t, 3 * s * t * t, t**3], axis=1)


def bernstein_derivative(t: FloatArray) -> FloatArray:
    """``(m, 4)`` derivative of the cubic Bernstein basis with respect to ``t``."""
    t = np.asarray(t, dtype=np.float64)[:, None]
    s = 1.0 - t
    return np.concatenate([-3 * s * s, 3 * s * s - 6 * s * t, 6 * s * t - 3 * t * t, 3 * t * t], axis=1)


def evaluate(control_points: FloatArray, u: FloatArray) -> FloatArray:
    """Points at chain parameters ``u`` in ``[0, n_seg]`` (segment ``floor(u)``, local ``t = u - k``)."""
    seg = segments(control_points)
    k, t = _split(u, len(seg))
    return np.einsum("mi,mid->md", bernstein(t), seg[k])


def derivative(control_points: FloatArray, u: FloatArray) -> FloatArray:
    """``dB/du`` at chain parameters ``u``."""
    seg = segments(control_points)
    k, t = _split(u, len(seg))
    return np.einsum("mi,mid->md", bernstein_derivative(t), seg[k])


def _split(u: FloatArray, n_seg: int) -> tuple[NDArray[np.int64], FloatArray]:
    u = np.clip(np.asarray(u, dtype=np.float64), 0.0, float(n_seg))
    k = np.minimum(np.floor(u).astype(np.int64), n_seg - 1)
    return k, u - k


def arc_length(control_points: FloatArray) -> float:
    """True arc length (16-point Gauss-Legendre per segment), in the units of the columns."""
    seg = segments(control_points)
    d = np.einsum("mi,kid->kmd", bernstein_derivative(GL_NODES), seg)
    return float(np.sum(np.linalg.norm(d, axis=2) @ GL_WEIGHTS))


def sample_uniform(control_points: FloatArray, per_segment: int) -> FloatArray:
    """``(n_seg * per_segment + 1, D)`` points at equal parameter steps, end points included."""
    n = n_segments(control_points)
    return evaluate(control_points, np.linspace(0.0, float(n), n * per_segment + 1))


def sample_by_length(control_points: FloatArray, spacing: float, columns: int = 2) -> tuple[FloatArray, FloatArray]:
    """Points roughly every ``spacing`` of arc length measured over the first ``columns`` columns.

    Returns ``(points (m, D), cumulative_length (m,))``; both end points are included.
    """
    require(spacing > 0, "spacing", f"must be > 0, got {spacing}")
    dense = sample_uniform(control_points, 64)
    steps = np.linalg.norm(np.diff(dense[:, :columns], axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(steps)])
    n = max(int(np.ceil(cum[-1] / spacing)), 1)
    targets = np.linspace(0.0, cum[-1], n + 1)
    u_dense = np.linspace(0.0, float(n_segments(control_points)), len(dense))
    u = np.interp(targets, cum, u_dense)
    return evaluate(control_points, u), targets


def is_c1(control_points: FloatArray, tol: float = 1e-6) -> bool:
    """True when every interior joint is the midpoint of its two neighbouring control points."""
    n = n_segments(control_points)
    for k in range(1, n):
        j = control_points[3 * k]
        mid = 0.5 * (control_points[3 * k - 1] + control_points[3 * k + 1])
        if np.linalg.norm(j - mid) > tol * max(1.0, float(np.linalg.norm(j))):
            return False
    return True


def polyline_to_chain(points: FloatArray) -> FloatArray:
    """A C1 chain through ``(n, D)`` points (Catmull-Rom tangents, one segment per consecutive pair)."""
    p = np.asarray(points, dtype=np.float64)
    require(len(p) >= 2, "points", f"needs at least 2 points, got {len(p)}")
    tangent = np.empty_like(p)
    tangent[1:-1] = 0.5 * (p[2:] - p[:-2])
    tangent[0] = p[1] - p[0]
    tangent[-1] = p[-1] - p[-2]
    rows = [p[0]]
    for k in range(len(p) - 1):
        rows.extend([p[k] + tangent[k] / 3.0, p[k + 1] - tangent[k + 1] / 3.0, p[k + 1]])
    return np.asarray(rows)
