"""Datum patterns: expanding squares and IAMSAR sector searches from one point, one per UAV, interleaved."""

from __future__ import annotations

import time
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from planner.context import PlanningContext
from planner.paths import polyline_length_m
from planner.pattern_fit import caps_m, datum_enu_m, fit_route, pattern_altitude_m, pattern_area, swath_spacing_m
from planner.pattern_geometry import clamp_to, order_across, sector_star, square_spiral, truncate
from planner.pipeline import finish
from planner.plan import PlanResult
from planner.scenario import UavSpec

FloatArray = NDArray[np.float64]


def expanding_square_centres_enu_m(datum_enu_m: FloatArray, n_uavs: int, spacing_m: float) -> FloatArray:
    """``(n, 2)`` centres of the team's interleaved spirals: ``datum + (k - (n - 1) / 2) S (1, 1)``."""
    k = np.arange(n_uavs) - 0.5 * (n_uavs - 1)
    return np.asarray(datum_enu_m + k[:, None] * spacing_m * np.array([1.0, 1.0]))


def plan_expanding_square(
    ctx: PlanningContext,
    alt_agl_m: float,
    rng: np.random.Generator,
    datum: str = "lkp",
    lengths_m: Mapping[str, float] | None = None,
) -> PlanResult:
    """Expanding squares from the datum, legs ``d, d, 2d, 2d, 3d, ...`` with right turns, ``d = n S``.

    Team split: UAV ``k`` (in the order of its start/end midpoint along the diagonal) flies a spiral of
    step ``n S`` centred ``(k - (n - 1) / 2) S`` east and north of the datum, so the team's parallel
    passes interleave exactly ``S`` apart and no two UAVs fly the same pass (rotated copies of one square
    would instead re-fly the same ground near the datum, where the square is meant to be densest). Each
    route is ``start -> spiral -> end``; the spiral runs as far as the budget allows (the last leg cut
    short), its corners held inside the area.
    """
    t0 = time.perf_counter()
    h = pattern_altitude_m(ctx, alt_agl_m)
    s = swath_spacing_m(ctx, h)
    uavs = ctx.world.scenario.uav_team.uavs
    area = pattern_area(ctx)
    mids = np.array([0.5 * (u.start_enu_m + u.end_enu_m) for u in uavs]).reshape(-1, 2)
    rank = order_across(mids, np.array([1.0, 1.0]) / np.sqrt(2.0))
    centres = expanding_square_centres_enu_m(datum_enu_m(ctx, datum), len(uavs), s)
    cps = []
    for u, k, cap in zip(uavs, rank, caps_m(ctx, lengths_m), strict=True):
        centre = clamp_to(centres[k][None], area)[0]
        reach = float(np.abs(area - centre).max())
        lead = np.vstack([u.start_enu_m, square_spiral(centre, len(uavs) * s, reach)])

        def route(t: float, lead: FloatArray = lead, u: UavSpec = u) -> FloatArray:
            head = truncate(lead, t)  # the start stays put; the spiral is held inside the area
            return np.vstack([head[:1], clamp_to(head[1:], area), u.end_enu_m])

        cps.append(fit_route(ctx, u, route, polyline_length_m(lead), h, cap, rng))
    return finish(ctx, "expanding_square", cps, t0, False, 0)


def sector_rotations_deg(n_uavs: int, star_sets: int = 1) -> FloatArray:
    """``(n, star_sets)`` bearing rotations: UAV ``k``'s star ``j`` is rotated ``(j n + k) 60 / (n sets)``
    degrees, so all radial legs of the team are ``60 / (n sets)`` degrees apart and none is flown twice."""
    k = np.arange(n_uavs)[:, None] + n_uavs * np.arange(star_sets)[None, :]
    return np.asarray(k * 60.0 / (n_uavs * star_sets), dtype=np.float64)


def plan_sector_search(
    ctx: PlanningContext,
    alt_agl_m: float,
    rng: np.random.Generator,
    datum: str = "lkp",
    star_sets: int = 1,
    lengths_m: Mapping[str, float] | None = None,
) -> PlanResult:
    """IAMSAR sector search: each UAV flies ``star_sets`` three-triangle stars through the datum
    (:func:`planner.pattern_geometry.sector_star`), rotated per :func:`sector_rotations_deg`; route
    ``start -> datum -> stars -> end``, the radius the largest that fits the UAV's budget (so a UAV far
    from the datum flies a smaller star), the corners held inside the area.

    The camera swath does not enter the geometry (IAMSAR fixes the angles, the budget the radius); the
    altitude only sets what the camera sees along the legs.
    """
    t0 = time.perf_counter()
    h = pattern_altitude_m(ctx, alt_agl_m)
    uavs = ctx.world.scenario.uav_team.uavs
    area = pattern_area(ctx)
    centre = clamp_to(datum_enu_m(ctx, datum)[None], area)[0]
    rotations = sector_rotations_deg(len(uavs), star_sets)
    longest = float(np.linalg.norm(np.ptp(area, axis=0)))
    cps = []
    for u, rot, cap in zip(uavs, rotations, caps_m(ctx, lengths_m), strict=True):

        def route(radius_m: float, rot: FloatArray = rot, u: UavSpec = u) -> FloatArray:
            stars = np.vstack([sector_star(centre, radius_m, float(r)) for r in rot])
            return np.vstack([u.start_enu_m, clamp_to(stars, area), u.end_enu_m])

        cps.append(fit_route(ctx, u, route, longest, h, cap, rng))
    return finish(ctx, "sector_search", cps, t0, False, 0)
