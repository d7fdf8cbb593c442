"""Route geometry of the classic search patterns (pure 2-D, metres, no flight rules).

Every function here builds or trims ``(k, 2)`` ENU polylines; sizing them to a budget, no-fly detours and
chain fitting live in :mod:`planner.pattern_fit`. Angles: ``direction_deg`` is counter-clockwise from
east (the ENU x axis), bearings are clockwise from north (as IAMSAR draws the sector search).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from planner.geometry import line_polygon_intervals
from planner.paths import polyline_length_m

FloatArray = NDArray[np.float64]


def unit(direction_deg: float) -> FloatArray:
    """``(2,)`` unit vector ``direction_deg`` counter-clockwise from east."""
    a = np.radians(direction_deg)
    return np.array([np.cos(a), np.sin(a)])


def rectangle(extent_m: tuple[float, float, float, float], inset_m: float = 0.0) -> FloatArray:
    """``(4, 2)`` counter-clockwise corners of ``(x_min, x_max, y_min, y_max)`` shrunk by ``inset_m``."""
    x0, x1, y0, y1 = extent_m
    x0, x1, y0, y1 = x0 + inset_m, x1 - inset_m, y0 + inset_m, y1 - inset_m
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])


def clamp_to(points_enu_m: FloatArray, box_enu_m: FloatArray) -> FloatArray:
    """``(k, 2)`` points moved into the axis-aligned ``(4, 2)`` rectangle ``box_enu_m`` (nearest point)."""
    lo, hi = box_enu_m.min(axis=0), box_enu_m.max(axis=0)
    return np.asarray(np.clip(points_enu_m, lo, hi))


def truncate(points_enu_m: FloatArray, length_m: float) -> FloatArray:
    """The first ``length_m`` metres of a ``(k, 2)`` polyline, ``(j, 2)`` with ``j <= k + 1``."""
    steps = np.linalg.norm(np.diff(points_enu_m, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(steps)])
    if length_m >= cum[-1]:
        return points_enu_m
    i = int(np.searchsorted(cum, length_m, side="right"))  # cum[i - 1] <= length_m < cum[i]
    f = (length_m - cum[i - 1]) / max(steps[i - 1], 1e-12)
    cut = points_enu_m[i - 1] + f * (points_enu_m[i] - points_enu_m[i - 1])
    return np.vstack([points_enu_m[:i], cut])


def lane_on_line(
    origin_enu_m: FloatArray, direction: FloatArray, polygons: list[FloatArray], centre_s_m: float, length_m: float
) -> FloatArray | None:
    """The ``(2, 2)`` lane of ``length_m`` on the line ``origin + s * direction`` inside every polygon.

    The lane is centred on ``s = centre_s_m`` and slid along its line to stay inside the longest piece of
    the line that all ``polygons`` contain (cut to that piece if longer); ``None`` if there is none.
    """
    lo, hi = -np.inf, np.inf
    for poly in polygons:
        pieces = line_polygon_intervals(origin_enu_m, direction, poly)
        if not pieces:
            return None
        s0, s1 = max(pieces, key=lambda iv: iv[1] - iv[0])
        lo, hi = max(lo, s0), min(hi, s1)
    if hi <= lo:
        return None
    half = 0.5 * min(length_m, hi - lo)
    c = float(np.clip(centre_s_m, lo + half, hi - half))
    return np.stack([origin_enu_m + (c - half) * direction, origin_enu_m + (c + half) * direction])


def spaced_offsets_m(lo_m: float, hi_m: float, spacing_m: float) -> FloatArray:
    """``(n,)`` lane offsets exactly ``spacing_m`` apart covering ``[lo, hi]``: the fewest lanes whose
    swaths reach both ends, the set centred (the overlap at the two ends is the same)."""
    width = max(hi_m - lo_m, 0.0)
    n = max(1, int(np.ceil(width / spacing_m - 1e-9)))
    return np.asarray(lo_m + 0.5 * (width - (n - 1) * spacing_m) + np.arange(n) * spacing_m)


def sweep_route(start_enu_m: FloatArray, lanes: list[FloatArray], end_enu_m: FloatArray) -> FloatArray:
    """Start -> every lane, boustrophedon -> end, ``(k, 2)``: the shortest of the four ways to fly it
    (lanes in either order, the first lane entered at either end)."""
    if not lanes:
        return np.vstack([start_enu_m, end_enu_m])
    return min(_sweep_ways(start_enu_m, lanes, end_enu_m), key=polyline_length_m)


def square_spiral(centre_enu_m: FloatArray, step_m: float, reach_m: float) -> FloatArray:
    """Expanding square from ``centre``: legs ``step, step, 2 step, 2 step, ...`` north, east, south,
    west (right turns), ``(k, 2)``; parallel passes are ``step_m`` apart.

    Leg ``i >= 1`` runs along a side ``ceil(i / 4) step`` from the centre (Chebyshev distance); legs are
    added until the next one would lie wholly beyond ``reach_m`` (in that same distance).
    """
    headings = np.array([[0.0, 1.0], [1.0, 0.0], [0.0, -1.0], [-1.0, 0.0]])
    pts = [np.asarray(centre_enu_m, dtype=np.float64)]
    i = 0
    while i == 0 or np.ceil(i / 4) * step_m <= reach_m:
        pts.append(pts[-1] + headings[i % 4] * (i // 2 + 1) * step_m)
        i += 1
    return np.asarray(pts)


def sector_star(centre_enu_m: FloatArray, radius_m: float, rotation_deg: float) -> FloatArray:
    """IAMSAR sector search from ``centre``: three 60-degree triangles with 120-degree turns, ``(10, 2)``.

    Datum -> bearing ``r`` -> ``r + 60`` -> datum -> ``r + 240`` -> ``r + 300`` -> datum -> ``r + 120``
    -> ``r + 180`` -> datum, every vertex ``radius_m`` from the datum (``r = rotation_deg``): nine legs of
    ``radius_m``, the radial legs on the six bearings ``r + 60 j``.
    """
    bearings = rotation_deg + np.array([0.0, 60.0, 240.0, 300.0, 120.0, 180.0])
    rim = centre_enu_m + radius_m * np.column_stack([np.sin(np.radians(bearings)), np.cos(np.radians(bearings))])
    c = np.asarray(centre_enu_m, dtype=np.float64)
    return np.vstack([c, rim[0], rim[1], c, rim[2], rim[3], c, rim[4], rim[5], c])


def order_across(points_enu_m: FloatArray, normal: FloatArray) -> NDArray[np.int64]:
    """Rank of each ``(n, 2)`` point along ``normal`` (0 = smallest): which strip each UAV should get so
    that no two UAVs cross to reach theirs (the sorted matching is the shortest on a line)."""
    order = np.argsort(points_enu_m @ normal, kind="stable")
    rank = np.empty(len(order), dtype=np.int64)
    rank[order] = np.arange(len(order))
    return rank


def _sweep_ways(start_enu_m: FloatArray, lanes: list[FloatArray], end_enu_m: FloatArray) -> list[FloatArray]:
    out = []
    ends = [lane.tolist() for lane in lanes]  # plain floats: this runs for every size a pattern is fitted at
    for ordered in (ends, ends[::-1]):
        for first in (ordered[0], ordered[0][::-1]):
            pts = [np.asarray(start_enu_m, dtype=np.float64).tolist()]
            here = first[0]
            for lane in [first, *ordered[1:]]:
                a, b = lane if math.dist(lane[0], here) <= math.dist(lane[1], here) else lane[::-1]
                pts.extend([a, b])
                here = b
            out.append(np.asarray([*pts, np.asarray(end_enu_m, dtype=np.float64).tolist()]))
    return out


def interleaved(lanes: list[FloatArray], min_gap_lanes: int) -> list[FloatArray]:
    """``lanes`` (side by side, in order across) in an order whose consecutive lanes are at least
    ``min_gap_lanes`` apart, for aircraft that cannot turn into the next lane (fixed-wing): the first half
    and the second half taken in turn, ``0, k, 1, k + 1, ...`` with ``k = ceil(m / 2)``, so the gaps are ``k``
    and ``k - 1``. Unchanged when ``min_gap_lanes <= 1`` or when there are too few lanes for the gap (the
    aircraft then turns about between neighbouring lanes the long way, :mod:`planner.dubins`)."""
    m = len(lanes)
    k = (m + 1) // 2
    if min_gap_lanes <= 1 or m <= 1 or k - 1 < min_gap_lanes:
        return lanes
    order = [i for pair in zip(range(k), range(k, m), strict=False) for i in pair]
    if m % 2:
        order.append(k - 1)
    return [lanes[i] for i in order]
