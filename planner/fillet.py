"""Routes an aircraft with a minimum turn radius can fly: every corner of a polyline rounded by a circular arc.

A corner turning by ``phi`` is replaced by an arc of radius ``R`` tangent to both legs, ``d = R tan(phi / 2)``
from the corner along each. Arcs are cubic Bezier pieces of at most 90 degrees (handle ``4/3 tan(theta / 4) R``,
a radius within about 1 % of ``R``); straight legs between them are cubics with collinear control points whose
handles equal the arcs' next to them, so the chain is C1 in the strict sense of :func:`planner.bezier.is_c1`.
A route whose legs are too short for its corners' tangent lengths cannot be rounded at that radius.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from planner.dubins import RADIUS_MARGIN
from planner.errors import NoFeasiblePathError

FloatArray = NDArray[np.float64]
_STRAIGHT = 1e-3  # turns below this (radians) are no corner
MAX_SPLITS = 4  # an arc may be cut into up to 2^4 times its quarter-turn pieces to fit a short leg


def _rot90(v: FloatArray) -> FloatArray:
    return np.array([-v[1], v[0]])


def _corner(prev: FloatArray, here: FloatArray, nxt: FloatArray) -> tuple[FloatArray, FloatArray, float]:
    u_in = (here - prev) / np.linalg.norm(here - prev)
    u_out = (nxt - here) / np.linalg.norm(nxt - here)
    cross = float(u_in[0] * u_out[1] - u_in[1] * u_out[0])
    phi = math.atan2(cross, float(u_in @ u_out))
    return u_in, u_out, phi


def _arc_pieces(start: FloatArray, u_start: FloatArray, phi: float, radius_m: float, n: int) -> list[FloatArray]:
    """``n`` ``(4, 2)`` cubic pieces of the arc leaving ``start`` along ``u_start`` and turning by ``phi``."""
    theta = phi / n
    side = 1.0 if phi > 0 else -1.0
    centre = start + side * radius_m * _rot90(u_start)
    handle = 4.0 / 3.0 * math.tan(abs(theta) / 4.0) * radius_m
    pieces = []
    a, u = start, u_start
    for _ in range(n):
        c, s = math.cos(theta), math.sin(theta)
        u_next = np.array([c * u[0] - s * u[1], s * u[0] + c * u[1]])
        rel = a - centre
        b = centre + np.array([c * rel[0] - s * rel[1], s * rel[0] + c * rel[1]])
        pieces.append(np.array([a, a + handle * u, b - handle * u_next, b]))
        a, u = b, u_next
    return pieces


def fillet_chain(route_xyz: FloatArray, min_radius_m: float) -> FloatArray:
    """``(3 n + 1, 3)`` C1 control points flying ``(k, 3)`` ``[x, y, alt]`` route with every corner rounded
    to at least ``min_radius_m`` (altitudes follow the route's, linearly along each piece). Raises
    :class:`NoFeasiblePathError` naming the leg when legs are too short for the corners."""
    pts = _without_straight_corners(_dedupe(np.asarray(route_xyz, dtype=np.float64)))
    if len(pts) < 2:
        raise NoFeasiblePathError("a route needs two distinct points")
    radius = min_radius_m * RADIUS_MARGIN
    xy = pts[:, :2]
    corners: list[tuple[FloatArray, FloatArray, float]] = []  # (arc start, its heading, turn) per corner
    tangent = [0.0] * len(pts)
    for i in range(1, len(pts) - 1):
        u_in, _, phi = _corner(xy[i - 1], xy[i], xy[i + 1])
        if abs(phi) > math.pi - 1e-6:
            raise NoFeasiblePathError(f"route turns back on itself at {xy[i].round(1).tolist()} m")
        tangent[i] = radius * math.tan(abs(phi) / 2.0)
        corners.append((xy[i] - tangent[i] * u_in, u_in, phi))
    pieces = [max(1, math.ceil(abs(c[2]) / (math.pi / 2) - 1e-9)) for c in corners]
    for _ in range(MAX_SPLITS):
        arcs = [_arc_pieces(a, u, phi, radius, n) for (a, u, phi), n in zip(corners, pieces, strict=True)]
        short = _short_legs(pts, arcs, tangent)
        if not short:
            return _assemble(pts, arcs, tangent)
        for i in short:  # finer arc pieces have shorter handles, which leave more of the leg straight
            for j in (i - 1, i):
                if 0 <= j < len(pieces):
                    pieces[j] *= 2
    i = _short_legs(pts, arcs, tangent)[0]
    raise NoFeasiblePathError(
        f"leg of {np.linalg.norm(xy[i + 1] - xy[i]):.0f} m from {xy[i].round(1).tolist()} m is too short for its "
        f"turns at a {min_radius_m:g} m radius"
    )


def _short_legs(pts: FloatArray, arcs: list[list[FloatArray]], tangent: list[float]) -> list[int]:
    """Legs whose straight part cannot hold the handles of the arcs at its two ends."""
    xy = pts[:, :2]
    out = []
    for i in range(len(pts) - 1):
        leg = xy[i + 1] - xy[i]
        length = float(np.linalg.norm(leg))
        room = length - tangent[i] - tangent[i + 1]
        need = (_handle(arcs[i - 1][-1]) if i > 0 else 0.0) + (_handle(arcs[i][0]) if i < len(arcs) else 0.0)
        if room <= 1e-6 or room < need - 1e-9:
            out.append(i)
    return out


def _assemble(pts: FloatArray, arcs: list[list[FloatArray]], tangent: list[float]) -> FloatArray:
    xy = pts[:, :2]
    out: list[FloatArray] = []
    for i in range(len(pts) - 1):
        leg = xy[i + 1] - xy[i]
        u = leg / float(np.linalg.norm(leg))
        a = xy[i] + tangent[i] * u
        b = xy[i + 1] - tangent[i + 1] * u
        room = float(np.linalg.norm(b - a))
        h_a = _handle(arcs[i - 1][-1]) if i > 0 else room / 3.0
        h_b = _handle(arcs[i][0]) if i < len(arcs) else room / 3.0
        straight = np.array([a, a + h_a * u, b - h_b * u, b])
        out.extend(_with_altitude(straight, pts[i, 2], pts[i + 1, 2], i == 0))
        if i < len(arcs):
            for piece in arcs[i]:
                out.extend(_with_altitude(piece, pts[i + 1, 2], pts[i + 1, 2], False))
    return np.asarray(out)


def _handle(piece: FloatArray) -> float:
    return float(np.linalg.norm(piece[1] - piece[0]))


def _with_altitude(piece_xy: FloatArray, alt_a: float, alt_b: float, first: bool) -> list[FloatArray]:
    """The piece's control points, its height going from ``alt_a`` to ``alt_b`` with level ends (so that the
    joints stay C1 in height too); its first point only when it opens the chain (pieces share joints)."""
    alts = np.array([alt_a, alt_a, alt_b, alt_b])
    rows = [np.array([*piece_xy[k], alts[k]]) for k in range(4)]
    return rows if first else rows[1:]


def _without_straight_corners(points: FloatArray) -> FloatArray:
    """Drop interior points where the route goes straight on (nothing to round there)."""
    if len(points) < 3:
        return points
    keep = [0]
    for i in range(1, len(points) - 1):
        if abs(_corner(points[keep[-1], :2], points[i, :2], points[i + 1, :2])[2]) >= _STRAIGHT:
            keep.append(i)
    keep.append(len(points) - 1)
    return points[keep]


def _dedupe(points: FloatArray) -> FloatArray:
    keep = [0]
    for i in range(1, len(points)):
        if np.linalg.norm(points[i, :2] - points[keep[-1], :2]) > 1e-6:
            keep.append(i)
    return points[keep]
