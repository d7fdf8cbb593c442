"""What every classic pattern shares: its altitude and lane spacing, its datum, and sizing a route to a budget.

A pattern is a family of planar routes ``start -> pattern -> end`` indexed by one size (a lane length, a
radius, a length along a spiral) whose length grows with the size. :func:`fit_route` picks the largest size
whose route, flown at the pattern's altitude after no-fly detours (:func:`planner.paths.detour_polyline`)
and chain fitting (:func:`planner.paths.fit_chain`), stays within the UAV's cap as measured on the final
curve (:func:`planner.safety.flown_length_m`): bisection on the planar length, then the aim is lowered by
what the flown curve (terrain, detours, rounded corners) adds, until the curve fits.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
from numpy.typing import NDArray

from planner.context import PlanningContext
from planner.dubins import RADIUS_MARGIN, lanes_chain
from planner.errors import NoFeasiblePathError, require
from planner.fillet import fillet_chain
from planner.paths import detour_polyline, fit_chain, polyline_length_m
from planner.pattern_geometry import rectangle
from planner.safety import budget_cap_m, flown_length_m
from planner.scenario import UavSpec
from planner.seeding import swath_m

FloatArray = NDArray[np.float64]
RouteOf = Callable[[float], FloatArray]
DATUMS = ("lkp", "centroid")
FIT_ROUNDS = 8
SMALLEST_SIZE = 0.02  # the smallest size tried when no planar aim fits (turns make the flown curve much longer)
FILL_TOLERANCE = 0.002  # a pattern is sized once its flown curve is within 0.2 % of the cap
_INSET_M = 1.0  # lane ends and pattern corners keep this much more than the rules' margin from the area edge


def pattern_altitude_m(ctx: PlanningContext, alt_agl_m: float) -> float:
    """``alt_agl_m`` clipped to the team's altitude band."""
    return float(np.clip(alt_agl_m, ctx.rules.alt_min_agl_m, ctx.rules.alt_max_agl_m))


def pattern_area(ctx: PlanningContext) -> FloatArray:
    """``(4, 2)`` rectangle the patterns' lanes and corners stay in: the area inset by the margin + 1 m, and
    for a fixed-wing team by the room its turns beyond a lane's end take (two turn radii)."""
    turns = max((u.limits.min_turn_radius_m for u in ctx.world.scenario.uav_team.uavs), default=0.0)
    return rectangle(ctx.rules.extent_m, ctx.rules.margin_m + _INSET_M + 2.0 * RADIUS_MARGIN * turns)


def swath_spacing_m(ctx: PlanningContext, alt_agl_m: float) -> float:
    """Lane spacing at ``alt_agl_m``: the camera swath ``2 h tan(fov / 2)`` (fov of the scenario's team)."""
    return swath_m(alt_agl_m, ctx.world.scenario.uav_team.camera_fov_deg)


def datum_enu_m(ctx: PlanningContext, datum: str) -> FloatArray:
    """``(2,)`` datum: ``"lkp"`` the last known point, ``"centroid"`` the probability-weighted centre of
    the planning heatmap ``ctx.heatmap`` (the belief the UAVs plan against)."""
    require(datum in DATUMS, "pattern.datum", f"must be one of {list(DATUMS)}, got {datum!r}")
    if datum == "lkp":
        return np.array(ctx.world.scenario.lkp_enu_m, dtype=np.float64)
    p = ctx.heatmap.probability.ravel()
    centres = ctx.heatmap.grid.cell_centres_enu_m()
    return np.asarray(p @ centres / p.sum())


def caps_m(ctx: PlanningContext, lengths_m: Mapping[str, float] | None = None) -> list[float]:
    """Per UAV, the length its path may have: ``lengths_m[uav_id]`` if given, never more than
    :func:`planner.safety.budget_cap_m` of its budget."""
    lengths = lengths_m or {}
    uavs = ctx.world.scenario.uav_team.uavs
    return [min(lengths.get(u.uav_id, u.path_length_budget_m), budget_cap_m(u.path_length_budget_m)) for u in uavs]


def largest_size(fits: Callable[[float], bool], lo: float, hi: float, tolerance: float = 1e-4) -> float | None:
    """The largest ``s`` in ``[lo, hi]`` with ``fits(s)``, to within ``tolerance`` of the interval's width
    (bisection; ``fits`` is assumed monotone), ``None`` if not even ``lo`` fits. The default sizes a route's
    length to a few parts in 10,000, ten times finer than :data:`FILL_TOLERANCE`."""
    if not fits(lo):
        return None
    if fits(hi):
        return hi
    width = tolerance * (hi - lo)
    while hi - lo > width:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return lo


def largest_count(fits: Callable[[int], bool], lo: int, hi: int) -> int:
    """The largest integer ``n`` in ``[lo, hi]`` with ``fits(n)`` (monotone), ``lo`` if none fits."""
    while lo < hi:
        mid = (lo + hi + 1) // 2
        lo, hi = (mid, hi) if fits(mid) else (lo, mid - 1)
    return lo


def with_shoulders(route_enu_m: FloatArray, shoulder_m: float) -> FloatArray:
    """``(k, 2)`` route with a point ``shoulder_m`` before and after every corner (on legs long enough).

    The chain fit (Catmull-Rom tangents) rounds a corner over the legs next to it; the shoulders keep the
    rounding within a fraction of ``shoulder_m`` of the corner, so lanes and legs are flown straight.
    """
    out = [route_enu_m[0]]
    for i in range(1, len(route_enu_m) - 1):
        corner = route_enu_m[i]
        before = _toward(corner, route_enu_m[i - 1], shoulder_m)
        after = _toward(corner, route_enu_m[i + 1], shoulder_m)
        out.extend([p for p in (before, corner, after) if p is not None])
    out.append(route_enu_m[-1])
    return np.asarray(out)


def _toward(corner: FloatArray, other: FloatArray, shoulder_m: float) -> FloatArray | None:
    leg = float(np.linalg.norm(other - corner))
    return corner + (other - corner) * shoulder_m / leg if leg > 3.0 * shoulder_m else None


def route_chain(
    ctx: PlanningContext,
    route_enu_m: FloatArray,
    alt_agl_m: float,
    rng: np.random.Generator,
    min_turn_radius_m: float = 0.0,
    lane_route: bool = False,
) -> FloatArray:
    """``(3 n + 1, 3)`` control points of the ``(k, 2)`` route flown level at ``alt_agl_m`` AGL, detoured
    around no-fly zones: for a multirotor, corners shouldered (:func:`with_shoulders`, a quarter swath) and
    fitted to a C1 Bezier chain; with a minimum turn radius, every corner rounded by an arc of at least that
    radius (:func:`planner.fillet.fillet_chain`, which refuses legs too short for their turns), or for a lane
    route (``[start, lane ends in pairs, end]``, ``lane_route``) each lane straight and the connections
    Dubins paths (:func:`planner.dubins.lanes_chain`). Fixed-wing routes are not detoured: the final checks
    refuse one that enters a no-fly zone."""
    if min_turn_radius_m > 0 and lane_route and len(route_enu_m) >= 4 and len(route_enu_m) % 2 == 0:
        return lanes_chain(route_enu_m, alt_agl_m, min_turn_radius_m)
    if min_turn_radius_m > 0:
        pts = np.column_stack([route_enu_m, np.full(len(route_enu_m), alt_agl_m)])
        return fillet_chain(detour_polyline(pts, ctx.rules, ctx.params.rrt, rng), min_turn_radius_m)
    route = with_shoulders(route_enu_m, 0.25 * swath_spacing_m(ctx, alt_agl_m))
    pts = np.column_stack([route, np.full(len(route), alt_agl_m)])
    safe = detour_polyline(pts, ctx.rules, ctx.params.rrt, rng)
    return fit_chain(safe, ctx.rules, ctx.params.segment_length_m)


def _fits_within(route_of: RouteOf, length_m: float) -> Callable[[float], bool]:
    def fits(size: float) -> bool:
        return polyline_length_m(route_of(size)) <= length_m

    return fits


def fit_route(
    ctx: PlanningContext,
    uav: UavSpec,
    route_of: RouteOf,
    size_max: float,
    alt_agl_m: float,
    cap_m: float,
    rng: np.random.Generator,
    lane_route: bool = False,
) -> FloatArray:
    """Control points of ``route_of(s)`` for (about) the largest ``s`` in ``[0, size_max]`` whose flown curve
    is at most ``cap_m`` long; the straight ``start -> end`` if no size fits.

    ``route_of(s)``: ``(k, 2)`` route from ``uav.start_enu_m`` to ``uav.end_enu_m``, longer for larger ``s``.
    Each round sizes the route to a planar length (the aim), flies it and moves the aim by what the flown
    curve is over or under the cap, kept inside the bracket of aims known to fit and to overshoot (the
    detours and the terrain make the flown length a noisy function of the size); it stops within
    ``FILL_TOLERANCE`` of the cap, or keeps the longest curve that fit after ``FIT_ROUNDS`` rounds.
    """
    terrain = ctx.world.scenario.terrain
    best: tuple[float, FloatArray] | None = None
    fits_below, overshoots = -np.inf, np.inf  # aims known to fit / to overshoot
    aim = cap_m
    smallest_tried = False
    for _ in range(FIT_ROUNDS):
        size = largest_size(_fits_within(route_of, aim), 0.0, size_max)
        if size is None:  # the aim is below even the smallest route's planar length: fly that one once
            if smallest_tried:
                break
            size, smallest_tried = SMALLEST_SIZE * size_max, True
        try:
            cp = route_chain(ctx, route_of(size), alt_agl_m, rng, uav.limits.min_turn_radius_m, lane_route)
        except NoFeasiblePathError:  # e.g. lanes too short to fly at this size: try a larger one
            if uav.limits.min_turn_radius_m <= 0:
                raise
            fits_below = max(fits_below, aim)
            aim = _next_aim(aim + 0.1 * cap_m, fits_below, overshoots)
            continue
        flown = flown_length_m(cp, terrain)
        if flown <= cap_m:
            best = (flown, cp) if best is None or flown > best[0] else best
            if flown >= (1.0 - FILL_TOLERANCE) * cap_m:
                break
            fits_below = max(fits_below, aim)
        else:
            overshoots = min(overshoots, aim)
        aim = _next_aim(aim + cap_m - flown - 1.0, fits_below, overshoots)
    if best is None and uav.limits.min_turn_radius_m > 0:
        raise NoFeasiblePathError(
            f"UAV {uav.uav_id!r}: no route of this pattern fits {cap_m:.0f} m of path with turns of at least "
            f"{uav.limits.min_turn_radius_m:g} m radius"
        )
    if best is None:
        return route_chain(ctx, np.vstack([uav.start_enu_m, uav.end_enu_m]), alt_agl_m, rng)
    return best[1]


def _next_aim(step_m: float, fits_below_m: float, overshoots_m: float) -> float:
    """``step_m`` if it lies strictly inside the bracket, else the bracket's middle."""
    if fits_below_m < step_m < overshoots_m or not np.isfinite(fits_below_m + overshoots_m):
        return step_m
    return 0.5 * (fits_below_m + overshoots_m)
