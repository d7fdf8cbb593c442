"""Shortest level routes around no-fly cylinders: a visibility graph on polygons circumscribing the zones.

Every no-fly cylinder, grown by the rules' margin and ``CLEARANCE_M``, is circumscribed by a regular
``SIDES``-gon; a route from ``a`` to ``b`` runs through polygon corners, along straight legs that keep the
margin from every cylinder and stay in the area. Leg checks are exact (the distance from a segment to a
centre, not samples along it); the polygon's sides touch the grown circle, so a route along them keeps the
margin plus ``CLEARANCE_M`` and is at most ``1 / cos(pi / SIDES) - 1`` (2 % for 16 sides) longer than the
taut path round the circle. Corners outside the area or inside another zone are left out, so the area edge
and overlapping zones are respected; where no corner path exists there is no route.

The corner-to-corner graph depends only on the area, the zones and the margin and is built once for them
(:func:`zone_graph`); each route adds its two ends and runs Dijkstra on the small dense graph.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.sparse.csgraph import dijkstra

from planner.safety import FlightRules

FloatArray = NDArray[np.float64]
SIDES = 16  # sides of the polygon round each zone
CLEARANCE_M = 1.0  # corners and sides keep this much beyond the rules' margin
GRAPHS_KEPT = 32  # corner graphs kept for reuse (one per set of rules; a process plans with few)
_GRAPHS: dict[tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...], float], ZoneGraph] = {}


def segments_clear(a: FloatArray, b: FloatArray, rules: FlightRules) -> NDArray[np.bool_]:
    """``(m,)`` whether each horizontal segment ``a[i] -> b[i]`` (``(m, 2)``) keeps ``rules.margin_m`` from every
    no-fly cylinder and has both ends in the area (so, the area being a rectangle, all of it)."""
    a, b = np.atleast_2d(a)[:, :2], np.atleast_2d(b)[:, :2]
    x_min, x_max, y_min, y_max = rules.extent_m
    ok = np.ones(len(a), dtype=bool)
    for p in (a, b):
        ok &= (p[:, 0] >= x_min) & (p[:, 0] <= x_max) & (p[:, 1] >= y_min) & (p[:, 1] <= y_max)
    if len(rules.radii_m) == 0:
        return ok
    d = b - a  # (m, 2)
    to_c = rules.centres_m[None, :, :] - a[:, None, :]  # (m, k, 2)
    dd = np.maximum((d * d).sum(axis=1), 1e-18)[:, None]
    t = np.clip((to_c * d[:, None, :]).sum(axis=2) / dd, 0.0, 1.0)  # (m, k) closest point's parameter
    gap = np.linalg.norm(to_c - t[:, :, None] * d[:, None, :], axis=2) - rules.radii_m[None, :]
    return ok & (gap.min(axis=1) >= rules.margin_m)


class ZoneGraph:
    """The corners round the zones of one set of rules and the lengths of the clear legs between them."""

    def __init__(self, rules: FlightRules) -> None:
        self.rules = rules
        angles = 2.0 * np.pi * (np.arange(SIDES) + 0.5) / SIDES
        ring = np.column_stack([np.cos(angles), np.sin(angles)])
        corners = [
            c + ring * (r + rules.margin_m + CLEARANCE_M) / np.cos(np.pi / SIDES)
            for c, r in zip(rules.centres_m, rules.radii_m, strict=True)
        ]
        pts = np.vstack(corners) if corners else np.zeros((0, 2))
        keep = segments_clear(pts, pts, rules)  # in the area and clear of every zone
        self.corners_m: FloatArray = pts[keep]
        n = len(self.corners_m)
        i, j = np.triu_indices(n, k=1)
        clear = segments_clear(self.corners_m[i], self.corners_m[j], rules)
        self.lengths_m = np.zeros((n, n))  # 0 = no leg (scipy's dense graphs)
        length = np.linalg.norm(self.corners_m[i] - self.corners_m[j], axis=1)
        self.lengths_m[i[clear], j[clear]] = length[clear]
        self.lengths_m[j[clear], i[clear]] = length[clear]

    def route(self, a: FloatArray, b: FloatArray) -> FloatArray | None:
        """``(k, 2)`` the shortest corner route from ``a`` to ``b`` (ends included), ``None`` if there is none."""
        a, b = np.asarray(a[:2], dtype=np.float64), np.asarray(b[:2], dtype=np.float64)
        if segments_clear(a[None], b[None], self.rules)[0]:
            return np.vstack([a, b])
        n = len(self.corners_m)
        if n == 0:
            return None
        graph = np.zeros((n + 2, n + 2))
        graph[:n, :n] = self.lengths_m
        for end, k in ((a, n), (b, n + 1)):
            ends = np.repeat(end[None], n, axis=0)
            clear = segments_clear(ends, self.corners_m, self.rules)
            dist = np.where(clear, np.linalg.norm(self.corners_m - end, axis=1), 0.0)
            graph[k, :n] = graph[:n, k] = dist
        dist, pred = dijkstra(graph, directed=False, indices=n, return_predecessors=True)
        if not np.isfinite(dist[n + 1]):
            return None
        order, k = [], n + 1
        while k != n:
            order.append(k)
            k = int(pred[k])
        nodes = np.vstack([self.corners_m, a, b])
        return np.vstack([a, nodes[order[::-1]]])


def zone_graph(rules: FlightRules) -> ZoneGraph:
    """The :class:`ZoneGraph` of ``rules``, built once per distinct area, zones and margin (at most
    ``GRAPHS_KEPT`` kept)."""
    key = (
        tuple(float(v) for v in rules.extent_m),
        tuple(float(v) for v in np.ravel(rules.centres_m)),
        tuple(float(v) for v in rules.radii_m),
        float(rules.margin_m),
    )
    graph = _GRAPHS.get(key)
    if graph is None:
        if len(_GRAPHS) >= GRAPHS_KEPT:
            _GRAPHS.clear()  # (safe beside other threads' lookups; a graph is rebuilt in milliseconds)
        graph = _GRAPHS[key] = ZoneGraph(rules)
    return graph


def level_route(a: FloatArray, b: FloatArray, rules: FlightRules) -> FloatArray | None:
    """``(k, 3)`` the shortest route from ``a`` to ``b`` (``[x, y, alt_agl]``) round the no-fly zones, its height
    going linearly with distance from ``a``'s to ``b``'s; ``None`` where the corners give no route."""
    if segments_clear(a[None], b[None], rules)[0]:
        return np.vstack([a, b]).astype(np.float64)
    xy = zone_graph(rules).route(a, b)
    if xy is None:
        return None
    run = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
    share = run / run[-1] if run[-1] > 0 else np.zeros_like(run)
    return np.column_stack([xy, a[2] + share * (b[2] - a[2])])
