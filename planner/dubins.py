"""Turns a fixed-wing aircraft can fly: Dubins paths (turn, straight, turn at a given radius) between poses.

A pose is a point and a heading. Between two poses the shortest of the four turn-straight-turn words (LSL,
RSR, LSR, RSL) is taken: each turn a circular arc of radius ``R``, the straight tangent to both circles. LSL
and RSR always exist, so any two poses are joined. Arcs become cubic Bezier pieces of at most 45 degrees
(their radius within 0.1 % of the circle's), straights cubics with collinear control points: the chain is
G1 (tangent continuous) rather than C1 in the strict sense, which nothing downstream of the planners needs.

``lanes_chain`` flies a lane route (start, lane ends in pairs, end) with every lane straight and in full,
and every connection (launch to the first lane, lane to lane, the last lane to recovery) a Dubins path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.errors import NoFeasiblePathError

FloatArray = NDArray[np.float64]
RADIUS_MARGIN = 1.03  # arcs this much wider than the limit, so the cubic pieces stay above it
_MAX_PIECE = math.pi / 4
_TAU = 2.0 * math.pi


@dataclass(frozen=True, slots=True)
class Segment:
    """One piece of a Dubins path: ``turn`` +1 left, -1 right, 0 straight; ``amount`` radians or metres."""

    turn: int
    amount: float


def _heading(theta: float) -> FloatArray:
    return np.array([math.cos(theta), math.sin(theta)])


def _centre(p: FloatArray, theta: float, turn: int, r: float) -> FloatArray:
    return p + turn * r * np.array([-math.sin(theta), math.cos(theta)])


def _words(p0: FloatArray, t0: float, p1: FloatArray, t1: float, r: float) -> list[list[Segment]]:
    out = []
    for a, b in ((1, 1), (-1, -1), (1, -1), (-1, 1)):
        c0, c1 = _centre(p0, t0, a, r), _centre(p1, t1, b, r)
        v = c1 - c0
        d = float(np.linalg.norm(v))
        alpha = math.atan2(v[1], v[0])
        if a == b:
            phi, straight = alpha, d
        elif d >= 2.0 * r:
            phi = alpha + a * math.asin(2.0 * r / d)
            straight = math.sqrt(max(d * d - 4.0 * r * r, 0.0))
        else:
            continue
        first = (a * (phi - t0)) % _TAU
        last = (b * (t1 - phi)) % _TAU
        out.append([Segment(a, first), Segment(0, straight), Segment(b, last)])
    return out


def _length(word: list[Segment], r: float) -> float:
    return sum(s.amount if s.turn == 0 else s.amount * r for s in word)


def dubins(p0: FloatArray, t0: float, p1: FloatArray, t1: float, r: float) -> list[Segment]:
    """The shortest turn-straight-turn path from pose ``(p0, t0)`` to ``(p1, t1)`` (headings in radians,
    counter-clockwise from east) at turn radius ``r``."""
    return min(_words(np.asarray(p0, float), t0, np.asarray(p1, float), t1, r), key=lambda w: _length(w, r))


def _pieces(p: FloatArray, theta: float, word: list[Segment], r: float) -> tuple[list[FloatArray], FloatArray, float]:
    """``(4, 2)`` cubic pieces flying ``word`` from pose ``(p, theta)``, and the pose it ends in."""
    out = []
    for seg in word:
        if seg.turn == 0:
            if seg.amount > 1e-6:
                q = p + seg.amount * _heading(theta)
                out.append(np.array([p, p + (q - p) / 3.0, q - (q - p) / 3.0, q]))
                p = q
            continue
        n = max(1, math.ceil(seg.amount / _MAX_PIECE - 1e-9)) if seg.amount > 1e-9 else 0
        for _ in range(n):
            dtheta = seg.turn * seg.amount / n
            c = _centre(p, theta, seg.turn, r)
            end_theta = theta + dtheta
            q = c - seg.turn * r * np.array([-math.sin(end_theta), math.cos(end_theta)])
            h = 4.0 / 3.0 * math.tan(abs(dtheta) / 4.0) * r
            out.append(np.array([p, p + h * _heading(theta), q - h * _heading(end_theta), q]))
            p, theta = q, end_theta
    return out, p, theta


def lanes_chain(route_xy: FloatArray, alt_agl_m: float, min_turn_radius_m: float) -> FloatArray:
    """``(3 n + 1, 3)`` control points flying the ``(2 k + 2, 2)`` lane route ``[start, a_1, b_1, ..., a_k,
    b_k, end]`` level at ``alt_agl_m``: every lane ``a_i -> b_i`` straight, every connection a Dubins path at
    ``min_turn_radius_m`` (widened by ``RADIUS_MARGIN``); it leaves the start heading for the first lane and
    reaches the end heading away from the last."""
    pts = np.asarray(route_xy, dtype=np.float64)
    if len(pts) < 4 or len(pts) % 2:
        raise NoFeasiblePathError(f"a lane route needs a start, lane end pairs and an end, got {len(pts)} points")
    r = min_turn_radius_m * RADIUS_MARGIN
    lanes = [(pts[i], pts[i + 1]) for i in range(1, len(pts) - 1, 2) if np.linalg.norm(pts[i + 1] - pts[i]) > 1.0]
    if not lanes:
        raise NoFeasiblePathError("a lane route without a lane longer than 1 m")
    heads = [math.atan2(*(b - a)[::-1]) for a, b in lanes]
    poses = [(pts[0], _bearing(pts[0], lanes[0][0], heads[0]))]
    pieces: list[FloatArray] = []
    p, theta = poses[0]
    for (a, b), h in zip(lanes, heads, strict=True):
        path, p, theta = _pieces(p, theta, dubins(p, theta, a, h, r), r)
        lane, p, theta = _pieces(a, h, [Segment(0, float(np.linalg.norm(b - a)))], r)
        pieces += path + lane
    end_heading = _bearing(p, pts[-1], theta)
    path, _, _ = _pieces(p, theta, dubins(p, theta, pts[-1], end_heading, r), r)
    pieces += path
    return _stack(pieces, alt_agl_m)


def _bearing(a: FloatArray, b: FloatArray, fallback: float) -> float:
    d = b - a
    return math.atan2(d[1], d[0]) if np.linalg.norm(d) > 1e-6 else fallback


def _stack(pieces: list[FloatArray], alt_agl_m: float) -> FloatArray:
    rows = [pieces[0][0]]
    for piece in pieces:
        rows.extend(piece[1:])
    xy = np.asarray(rows)
    return np.column_stack([xy, np.full(len(xy), alt_agl_m)])
