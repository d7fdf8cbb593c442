"""Lawnmower (boustrophedon) sweeps over polygons: lanes and the order they are flown or walked.

Shared by the human-searcher model and the UAV survey baseline. Lanes run parallel to the sweep
direction and are spaced evenly across the polygon; each lane is the longest chord of the polygon on its
line, shortened at both ends by ``end_margin_frac`` of its length.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from planner.geometry import line_polygon_intervals

FloatArray = NDArray[np.float64]


def principal_direction(polygon_enu_m: FloatArray) -> FloatArray:
    """Unit vector along the polygon's longest extent (principal axis of its vertices)."""
    centred = polygon_enu_m - polygon_enu_m.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    d = vt[0]
    # Deterministic sign: prefer north, then east.
    if d[1] < 0 or (d[1] == 0 and d[0] < 0):
        d = -d
    return np.asarray(d / np.linalg.norm(d))


def survey_lanes(
    polygon_enu_m: FloatArray,
    n_lanes: int,
    direction: FloatArray | None = None,
    toward_enu_m: FloatArray | None = None,
    end_margin_frac: float = 0.05,
) -> list[FloatArray]:
    """``n_lanes`` lanes, each a ``(2, 2)`` pair of end points, evenly spaced across the polygon.

    direction: unit lane direction (default: the principal axis).
    toward_enu_m: order the lanes from the side nearer this point (e.g. the entry point) to the far side.
    """
    d = principal_direction(polygon_enu_m) if direction is None else np.asarray(direction, dtype=np.float64)
    normal = np.array([-d[1], d[0]])
    offsets = polygon_enu_m @ normal
    lo, hi = float(offsets.min()), float(offsets.max())
    width = hi - lo
    cross = lo + (np.arange(n_lanes) + 0.5) * width / n_lanes
    if toward_enu_m is not None and abs(float(toward_enu_m @ normal) - hi) < abs(float(toward_enu_m @ normal) - lo):
        cross = cross[::-1]
    lanes: list[FloatArray] = []
    for c in cross:
        origin = normal * c
        intervals = line_polygon_intervals(origin, d, polygon_enu_m)
        if not intervals:
            continue
        s0, s1 = max(intervals, key=lambda iv: iv[1] - iv[0])
        margin = end_margin_frac * (s1 - s0)
        lanes.append(np.stack([origin + (s0 + margin) * d, origin + (s1 - margin) * d]))
    return lanes


def boustrophedon(lanes: list[FloatArray], start_enu_m: FloatArray) -> FloatArray:
    """Visit ``lanes`` in order, entering each at the end nearer the previous point; ``(2 k, 2)``."""
    points: list[FloatArray] = []
    here = np.asarray(start_enu_m, dtype=np.float64)
    for lane in lanes:
        a, b = lane
        if np.linalg.norm(b - here) < np.linalg.norm(a - here):
            a, b = b, a
        points.extend([a, b])
        here = b
    return np.asarray(points).reshape(-1, 2)
