"""Lane patterns: parallel track over a box on the datum, and the per-sector lawnmower survey.

Both fly straight lanes exactly one camera swath ``S`` apart, boustrophedon, each UAV its own disjoint
set of lanes, sized to its budget by :func:`planner.pattern_fit.fit_route`.
"""

from __future__ import annotations

import time
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from planner import bezier
from planner.context import PlanningContext
from planner.dubins import RADIUS_MARGIN, lanes_chain
from planner.errors import NoFeasiblePathError
from planner.paths import polyline_length_m
from planner.pattern_fit import (
    caps_m,
    datum_enu_m,
    fit_route,
    largest_count,
    pattern_altitude_m,
    pattern_area,
    swath_spacing_m,
)
from planner.pattern_geometry import (
    interleaved,
    lane_on_line,
    order_across,
    rectangle,
    spaced_offsets_m,
    sweep_route,
    truncate,
    unit,
)
from planner.pipeline import finish
from planner.plan import PlanResult
from planner.scenario import UavSpec
from planner.sweep import boustrophedon, principal_direction

FloatArray = NDArray[np.float64]


def default_lane_direction_deg(ctx: PlanningContext) -> float:
    """Lanes along the search area's longer side: 0 (east-west) unless the area is taller than wide (90)."""
    x0, x1, y0, y1 = ctx.rules.extent_m
    return 0.0 if x1 - x0 >= y1 - y0 else 90.0


class ParallelTrackBox:
    """Lanes ``spacing_m`` apart along ``direction`` in a box centred on the datum (slid into the area),
    ``n_uavs`` strips of ``lanes_per_uav`` lanes side by side across it; strip ``k`` is the ``k``-th from
    the low side of the normal (the normal is ``direction`` turned 90 degrees counter-clockwise)."""

    def __init__(self, area_enu_m: FloatArray, datum_enu_m: FloatArray, direction_deg: float, spacing_m: float) -> None:
        self.area_enu_m = area_enu_m
        self.direction = unit(direction_deg)
        self.normal = unit(direction_deg + 90.0)
        self.spacing_m = spacing_m
        self.datum_enu_m = datum_enu_m
        across = area_enu_m @ self.normal
        self.across_m = (float(across.min()), float(across.max()))

    def max_lanes_per_uav(self, n_uavs: int) -> int:
        """Enough lanes per UAV for the team's box to span the area across."""
        return int(np.ceil((self.across_m[1] - self.across_m[0]) / (n_uavs * self.spacing_m))) + 1

    def lanes(self, strip: int, n_uavs: int, lanes_per_uav: int, lane_length_m: float) -> list[FloatArray]:
        """Strip ``strip``'s ``(2, 2)`` lanes of ``lane_length_m`` (cut and slid to stay in the area)."""
        width = n_uavs * lanes_per_uav * self.spacing_m
        a0, a1 = self.across_m
        c = float(np.clip(self.datum_enu_m @ self.normal, a0 + width / 2, a1 - width / 2))
        if width >= a1 - a0:
            c = 0.5 * (a0 + a1)
        offsets = c - width / 2 + (strip * lanes_per_uav + np.arange(lanes_per_uav) + 0.5) * self.spacing_m
        along = float(self.datum_enu_m @ self.direction)
        area = [self.area_enu_m]
        found = [lane_on_line(self.normal * o, self.direction, area, along, lane_length_m) for o in offsets]
        return [lane for lane in found if lane is not None]


def plan_parallel_track(
    ctx: PlanningContext,
    alt_agl_m: float,
    rng: np.random.Generator,
    datum: str = "lkp",
    lane_direction_deg: float | None = None,
    aspect: float = 1.0,
    lengths_m: Mapping[str, float] | None = None,
) -> PlanResult:
    """Parallel track over a box centred on the datum, one contiguous strip of lanes per UAV.

    Strips are handed out across the box in the order of the UAVs' start/end midpoints, so no UAV crosses
    another's strip to reach its own. Sizing: the lanes per UAV ``m`` are the most for which every UAV's
    route ``start -> its m lanes (boustrophedon) -> end`` fits its cap with lanes ``aspect`` times the box
    width (``n m S``) long; then each UAV's lanes are lengthened (or shortened) to the longest that fit
    its own cap on the flown curve, so every UAV uses its budget and the strips stay disjoint.

    lane_direction_deg: counter-clockwise from east; default :func:`default_lane_direction_deg`.
    lengths_m: per ``uav_id``, a shorter length to fly than the budget (e.g. another plan's).
    """
    t0 = time.perf_counter()
    h = pattern_altitude_m(ctx, alt_agl_m)
    direction = default_lane_direction_deg(ctx) if lane_direction_deg is None else lane_direction_deg
    box = ParallelTrackBox(pattern_area(ctx), datum_enu_m(ctx, datum), direction, swath_spacing_m(ctx, h))
    uavs = ctx.world.scenario.uav_team.uavs
    caps = caps_m(ctx, lengths_m)
    n = len(uavs)
    strips = order_across(np.array([0.5 * (u.start_enu_m + u.end_enu_m) for u in uavs]).reshape(-1, 2), box.normal)

    def route(u: UavSpec, strip: int, m: int, lane_length_m: float) -> FloatArray:
        lanes = interleaved(box.lanes(strip, n, m, lane_length_m), turn_gap_lanes(u, box.spacing_m))
        return sweep_route(u.start_enu_m, lanes, u.end_enu_m)

    def team_fits(m: int) -> bool:
        length = aspect * n * m * box.spacing_m
        routes = [(u, route(u, int(k), m, length)) for u, k in zip(uavs, strips, strict=True)]
        return all(route_length_m(u, r) <= c for (u, r), c in zip(routes, caps, strict=True))

    m = largest_count(team_fits, 1, box.max_lanes_per_uav(max(n, 1)))
    longest = float(np.ptp(box.area_enu_m @ box.direction))
    cps = []
    for u, k, cap in zip(uavs, strips, caps, strict=True):

        def strip_route(lane_length_m: float, u: UavSpec = u, k: int = int(k)) -> FloatArray:
            return route(u, k, m, lane_length_m)

        cps.append(fit_route(ctx, u, strip_route, longest, h, cap, rng, lane_route=True))
    return finish(ctx, "parallel_track", cps, t0, False, 0)


def route_length_m(uav: UavSpec, route_enu_m: FloatArray) -> float:
    """Planar length of a lane route as ``uav`` flies it: the polyline, or with a turn radius its lanes and
    the Dubins turns between them (:func:`planner.dubins.lanes_chain`)."""
    r = uav.limits.min_turn_radius_m
    if r <= 0 or len(route_enu_m) < 4:
        return polyline_length_m(route_enu_m)
    try:
        return float(bezier.arc_length(lanes_chain(route_enu_m, 0.0, r)[:, :2]))
    except NoFeasiblePathError:
        return np.inf


def turn_gap_lanes(uav: UavSpec, spacing_m: float) -> int:
    """Lanes a U-turn of ``uav`` must skip: its turning circle's diameter in lane spacings (1 for a
    multirotor, which turns into the next lane)."""
    r = uav.limits.min_turn_radius_m
    return 1 if r <= 0 else int(np.ceil(2.0 * r * RADIUS_MARGIN / spacing_m - 1e-9))


def survey_areas_enu_m(ctx: PlanningContext) -> list[FloatArray]:
    """Per UAV, the ``(k, 2)`` polygon it surveys, no two the same.

    With at least as many sectors as UAVs, sectors are assigned one to one, minimising the team's transit
    ``|start - sector centre| + |sector centre - end|`` (Hungarian assignment); otherwise the search area
    is split into one strip per UAV (:func:`area_strips_enu_m`).
    """
    s = ctx.world.scenario
    uavs = s.uav_team.uavs
    starts = np.array([u.start_enu_m for u in uavs]).reshape(-1, 2)
    ends = np.array([u.end_enu_m for u in uavs]).reshape(-1, 2)
    if not 0 < len(uavs) <= len(s.sectors):
        return area_strips_enu_m(ctx.rules.extent_m, 0.5 * (starts + ends))
    centres = np.array([sector.polygon_enu_m.mean(axis=0) for sector in s.sectors])
    to_sector = np.linalg.norm(starts[:, None] - centres[None], axis=2)
    cost = to_sector + np.linalg.norm(centres[None] - ends[:, None], axis=2)
    rows, cols = linear_sum_assignment(cost)
    chosen = dict(zip(rows.tolist(), cols.tolist(), strict=True))
    return [s.sectors[chosen[i]].polygon_enu_m for i in range(len(uavs))]


def area_strips_enu_m(extent_m: tuple[float, float, float, float], midpoints_enu_m: FloatArray) -> list[FloatArray]:
    """The area cut across its shorter side into one ``(4, 2)`` strip per ``(n, 2)`` UAV midpoint (its start
    and end's), strip ``k`` to the ``k``-th UAV along that side (so no UAV crosses another's strip)."""
    x0, x1, y0, y1 = extent_m
    n = len(midpoints_enu_m)
    wide = x1 - x0 >= y1 - y0
    cuts = np.linspace(y0, y1, n + 1) if wide else np.linspace(x0, x1, n + 1)
    rank = order_across(midpoints_enu_m, np.array([0.0, 1.0]) if wide else np.array([1.0, 0.0]))
    strips = []
    for k in rank:
        a, b = float(cuts[k]), float(cuts[k + 1])
        strips.append(rectangle((x0, x1, a, b) if wide else (a, b, y0, y1)))
    return strips


def survey_lanes_enu_m(
    polygon_enu_m: FloatArray, area_enu_m: FloatArray, spacing_m: float, toward_enu_m: FloatArray
) -> list[FloatArray]:
    """``(2, 2)`` lanes along the polygon's long axis, ``spacing_m`` apart across the part of it inside
    ``area_enu_m`` (:func:`planner.pattern_geometry.spaced_offsets_m`), each the longest chord of the
    polygon inside the area, ordered from the side nearer ``toward_enu_m``."""
    d = principal_direction(polygon_enu_m)
    normal = np.array([-d[1], d[0]])
    across, area_across = polygon_enu_m @ normal, area_enu_m @ normal
    lo, hi = max(across.min(), area_across.min()), min(across.max(), area_across.max())
    offsets = spaced_offsets_m(float(lo), float(hi), spacing_m)
    if abs(float(toward_enu_m @ normal) - offsets[-1]) < abs(float(toward_enu_m @ normal) - offsets[0]):
        offsets = offsets[::-1]
    found = [lane_on_line(normal * o, d, [polygon_enu_m, area_enu_m], 0.0, np.inf) for o in offsets]
    return [lane for lane in found if lane is not None]


def plan_sector_lawnmower(
    ctx: PlanningContext,
    alt_agl_m: float,
    rng: np.random.Generator,
    lengths_m: Mapping[str, float] | None = None,
    method: str = "lawnmower",
) -> PlanResult:
    """A survey of each UAV's own sector (:func:`survey_areas_enu_m`), QGroundControl style.

    Lanes run the sector's long axis, exactly one swath apart, from the side nearer the UAV's start; the
    surveyed part is sized to the budget: ``start -> lanes -> end`` flies as many lanes as fit, the last
    one cut short (the whole sector if the budget allows, and then no more).
    """
    t0 = time.perf_counter()
    h = pattern_altitude_m(ctx, alt_agl_m)
    spacing = swath_spacing_m(ctx, h)
    area = pattern_area(ctx)
    uavs = ctx.world.scenario.uav_team.uavs
    cps = []
    for u, polygon, cap in zip(uavs, survey_areas_enu_m(ctx), caps_m(ctx, lengths_m), strict=True):
        lanes = survey_lanes_enu_m(polygon, area, spacing, u.start_enu_m)
        lead = np.vstack([u.start_enu_m, boustrophedon(lanes, u.start_enu_m)])

        def route(t: float, lead: FloatArray = lead, u: UavSpec = u) -> FloatArray:
            return np.vstack([truncate(lead, t), u.end_enu_m])

        cps.append(fit_route(ctx, u, route, polyline_length_m(lead), h, cap, rng))
    return finish(ctx, method, cps, t0, False, 0)
