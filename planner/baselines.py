"""The paper's comparison plans (Table I) and the survey a pilot would really fly.

* ``no_uav``: searchers only.
* ``manual``: each UAV follows a searcher's track at a fixed height (15 m AGL), from its start to its end,
  as far as its budget allows.
* ``rrt_star``: the shortest collision-free path from start to end (RRT* with shortcutting), at the
  minimum altitude.
* ``lawnmower``: a QGroundControl-style survey of each UAV's own sector (or strip of the area) at a fixed
  altitude (60 m AGL by default), lanes along the sector's long axis one camera swath apart, as much of the
  sector as a flight as long as the risk plan's covers (:mod:`planner.pattern_lanes`; the other classic
  patterns are in :mod:`planner.patterns`).
All are detoured around no-fly zones and checked exactly like the risk plan.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from planner.context import PlanningContext
from planner.paths import detour_polyline, fit_chain
from planner.pattern_lanes import plan_sector_lawnmower
from planner.pipeline import finish
from planner.plan import PlanResult
from planner.safety import FlightRules, budget_cap_m, flown_length_m
from planner.scenario import UavSpec

FloatArray = NDArray[np.float64]
BASELINES = ("no_uav", "manual", "rrt_star", "lawnmower")


def plan_no_uav(ctx: PlanningContext) -> PlanResult:
    r0 = ctx.risk_model.no_uav_risk
    return PlanResult("no_uav", (), lambda: r0, r0, 0.0)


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
        follow = _inside(ctx.rules, _decimate(follow, 20.0))
        follow = follow[ctx.rules.nfz_clearance_m(follow) >= 2.0 * ctx.rules.margin_m]  # searchers may walk there
        route = _truncate_to_budget(u, follow, 0.9 * u.path_length_budget_m)
        cps.append(_fit_within_budget(ctx, u, route, h, rng))
    return finish(ctx, "manual", cps, t0, False, 0)


def _inside(rules: FlightRules, xy: FloatArray) -> FloatArray:
    """Points moved into the area by the rules' margin (searchers walk right up to its edge)."""
    x_min, x_max, y_min, y_max = rules.extent_m
    m = rules.margin_m
    return np.column_stack([np.clip(xy[:, 0], x_min + m, x_max - m), np.clip(xy[:, 1], y_min + m, y_max - m)])


def plan_lawnmower(
    ctx: PlanningContext, rng: np.random.Generator, lengths_m: Mapping[str, float] | None = None
) -> PlanResult:
    """Each UAV surveys its own sector at ``lawnmower_alt_agl_m``, lanes one swath apart, flying
    ``lengths_m[uav_id]`` (the risk plan's, usually; default and at most its budget):
    :func:`planner.pattern_lanes.plan_sector_lawnmower`."""
    return plan_sector_lawnmower(ctx, ctx.params.lawnmower_alt_agl_m, rng, lengths_m)


def _fit_within_budget(
    ctx: PlanningContext, uav: UavSpec, route_xy: FloatArray, alt_agl_m: float, rng: np.random.Generator
) -> FloatArray:
    """Detour, fit a chain and, if the flown path overshoots, drop route points from the end until it fits."""
    cap = budget_cap_m(uav.path_length_budget_m)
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
