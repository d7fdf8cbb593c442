"""The paper's comparison plans (Table I) and the survey a pilot would really fly.

* ``no_uav``: searchers only.
* ``manual``: each UAV follows a searcher's track at a fixed height (15 m AGL), from its start to its end,
  as far as its budget allows.
* ``rrt_star``: the shortest collision-free path from start to end (RRT* with shortcutting), at the
  minimum altitude.
* ``lawnmower``: a QGroundControl-style survey grid over the UAV's sector at a fixed altitude (60 m AGL by
  default), lanes along the sector's long axis, spaced so the whole flight is as long as the risk plan's.
All are detoured around no-fly zones and checked exactly like the risk plan.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from planner.context import PlanningContext
from planner.geometry import points_in_polygon
from planner.paths import detour_polyline, fit_chain, polyline_length_m
from planner.pipeline import finish
from planner.plan import PlanResult
from planner.safety import budget_cap_m, flown_length_m
from planner.scenario import UavSpec
from planner.sweep import boustrophedon, survey_lanes

FloatArray = NDArray[np.float64]
BASELINES = ("no_uav", "manual", "rrt_star", "lawnmower")


def plan_no_uav(ctx: PlanningContext) -> PlanResult:
    r0 = ctx.risk_model.no_uav_risk
    return PlanResult("no_uav", (), r0, r0, 0.0)


def plan_rrt_star(ctx: PlanningContext, rng: np.random.Generator) -> PlanResult:
    t0 = time.perf_counter()
    h = ctx.rules.alt_min_agl_m
    star = replace(ctx.params.rrt, star=True)
    cps = []
    for u in ctx.world.scenario.uav_team.uavs:
        ends = np.array([[*u.start_enu_m, h], [*u.end_enu_m, h]])
        cps.append(fit_chain(detour_polyline(ends, ctx.rules, star, rng), ctx.rules, ctx.params.segment_length_m))
    return finish(ctx, "rrt_star", cps, t0, False, 0)


def plan_manual(ctx: PlanningContext, rng: np.random.Generator) -> PlanResult:
    """UAV ``i`` follows searcher track ``i`` (cycling) at ``manual_alt_agl_m``."""
    t0 = time.perf_counter()
    tracks = ctx.world.searcher_tracks
    h = float(np.clip(ctx.params.manual_alt_agl_m, ctx.rules.alt_min_agl_m, ctx.rules.alt_max_agl_m))
    cps = []
    for i, u in enumerate(ctx.world.scenario.uav_team.uavs):
        follow = tracks[i % len(tracks)].positions_enu_m if tracks else np.zeros((0, 2))
        follow = _decimate(follow, 20.0)
        follow = follow[ctx.rules.nfz_clearance_m(follow) >= 2.0 * ctx.rules.margin_m]  # searchers may walk there
        route = _truncate_to_budget(u, follow, 0.9 * u.path_length_budget_m)
        cps.append(_fit_within_budget(ctx, u, route, h, rng))
    return finish(ctx, "manual", cps, t0, False, 0)


def plan_lawnmower(ctx: PlanningContext, rng: np.random.Generator, lengths_m: dict[str, float]) -> PlanResult:
    """Survey grids whose flown length matches ``lengths_m[uav_id]`` (the risk plan's, usually)."""
    t0 = time.perf_counter()
    h = float(np.clip(ctx.params.lawnmower_alt_agl_m, ctx.rules.alt_min_agl_m, ctx.rules.alt_max_agl_m))
    cps = []
    terrain = ctx.world.scenario.terrain
    for u in ctx.world.scenario.uav_team.uavs:
        target = min(lengths_m.get(u.uav_id, u.path_length_budget_m), budget_cap_m(u.path_length_budget_m))
        aim = target
        for _ in range(8):  # the fitted, detoured, terrain-following path is a little longer than its route
            route = survey_route(ctx, u, aim)
            pts = np.column_stack([route, np.full(len(route), h)])
            cp = fit_chain(detour_polyline(pts, ctx.rules, ctx.params.rrt, rng), ctx.rules, ctx.params.segment_length_m)
            flown = flown_length_m(cp, terrain)
            if flown <= target:
                break
            aim -= flown - target + 1.0
        else:  # still too long after the adjustments: shorten the route itself until it fits
            cp = _fit_within_budget(ctx, u, route, h, rng, target)
        cps.append(cp)
    return finish(ctx, "lawnmower", cps, t0, False, 0)


def survey_polygon(ctx: PlanningContext, uav: UavSpec) -> FloatArray:
    """The sector containing the UAV's start point (first match), else the whole search area."""
    for sector in ctx.world.scenario.sectors:
        if points_in_polygon(uav.start_enu_m[None], sector.polygon_enu_m, boundary_tol_m=1.0)[0]:
            return sector.polygon_enu_m
    x_min, x_max, y_min, y_max = ctx.world.scenario.grid.extent_m
    return np.array([[x_min, y_min], [x_max, y_min], [x_max, y_max], [x_min, y_max]])


def survey_route(ctx: PlanningContext, uav: UavSpec, target_m: float) -> FloatArray:
    """Start -> survey lanes -> end, ``(k, 2)``, as long as ``target_m`` (or as long as it can be).

    Lanes run the sector's length; their number is the fewest whose full-length survey reaches the
    target, and the lanes are then trimmed at both ends (the surveyed strip shrinks) until the route is
    exactly as long as the plan it is compared with.
    """
    polygon = survey_polygon(ctx, uav)
    best = np.vstack([uav.start_enu_m, uav.end_enu_m])
    if polyline_length_m(best) >= target_m:
        return best
    for n in range(1, 400):
        full = _survey(polygon, uav, n, 0.0)
        if polyline_length_m(full) < target_m:
            best = full
            continue
        lo, hi = 0.0, 0.49  # end margin fraction: larger is shorter
        if polyline_length_m(_survey(polygon, uav, n, hi)) > target_m:
            return best  # even the shortest n-lane survey overshoots: keep n - 1 full lanes
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            if polyline_length_m(_survey(polygon, uav, n, mid)) > target_m:
                lo = mid
            else:
                hi = mid
        return _survey(polygon, uav, n, hi)
    return best


def _survey(polygon: FloatArray, uav: UavSpec, n_lanes: int, margin_frac: float) -> FloatArray:
    lanes = survey_lanes(polygon, n_lanes, toward_enu_m=uav.start_enu_m, end_margin_frac=margin_frac)
    return np.vstack([uav.start_enu_m, boustrophedon(lanes, uav.start_enu_m), uav.end_enu_m])


def _fit_within_budget(
    ctx: PlanningContext,
    uav: UavSpec,
    route_xy: FloatArray,
    alt_agl_m: float,
    rng: np.random.Generator,
    target_m: float | None = None,
) -> FloatArray:
    """Detour, fit a chain and, if the flown path overshoots, drop route points from the end until it fits."""
    cap = min(target_m or uav.path_length_budget_m, budget_cap_m(uav.path_length_budget_m))
    terrain = ctx.world.scenario.terrain
    route = route_xy
    while True:
        pts = np.column_stack([route, np.full(len(route), alt_agl_m)])
        cp = fit_chain(detour_polyline(pts, ctx.rules, ctx.params.rrt, rng), ctx.rules, ctx.params.segment_length_m)
        if flown_length_m(cp, terrain) <= cap or len(route) <= 2:
            return cp
        route = np.vstack([route[:-2], route[-1:]])


def _decimate(track: FloatArray, spacing_m: float) -> FloatArray:
    if len(track) < 2:
        return track
    steps = np.linalg.norm(np.diff(track, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(steps)])
    s = np.arange(0.0, cum[-1], spacing_m)
    return np.column_stack([np.interp(s, cum, track[:, 0]), np.interp(s, cum, track[:, 1])])


def _truncate_to_budget(uav: UavSpec, follow: FloatArray, budget_m: float) -> FloatArray:
    """Start -> as much of ``follow`` as fits with the leg to the end -> end."""
    route = [uav.start_enu_m]
    used = 0.0
    for p in follow:
        leg = float(np.linalg.norm(p - route[-1]))
        if used + leg + float(np.linalg.norm(uav.end_enu_m - p)) > budget_m:
            break
        route.append(p)
        used += leg
    route.append(uav.end_enu_m)
    return np.asarray(route)
