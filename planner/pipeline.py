"""The risk-minimising team planner: seed informative routes, then Adam on the joint GP risk.

``plan_search`` is the one composer: context (rules, heatmap, risk model with the searchers factored once)
-> seeds (team orienteering through high-value sites at a few altitudes, no-fly detours by RRT*, fitted
C1 Bezier chains; the best by risk is kept) -> Adam on ``F = R / R_0 + a_L len_pen + a_N nfz_pen +
a_S bending`` -> the best iterate that passes every exact check.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from functools import partial

import numpy as np
import torch
from numpy.typing import NDArray

from planner import chain as chain_ops
from planner.chain import Chain
from planner.context import PlanningContext, make_context
from planner.errors import NoFeasiblePathError, SortieTooLongError
from planner.optimise import adam_optimise
from planner.params import PlannerParams
from planner.paths import detour_polyline, fit_chain
from planner.plan import PlanResult, UavPath
from planner.safety import FlightRules, PathCheck, budget_cap_m, check_path, flown_length_m
from planner.scenario import UavSpec
from planner.seeding import select_sites, swath_m, team_routes
from planner.separation import flight_track, stagger_launches
from planner.world import WorldModel

Tensor = torch.Tensor
FloatArray = NDArray[np.float64]
StopFn = Callable[[], bool]
StageProgress = Callable[[str, float], None]


def plan_search(
    world: WorldModel,
    params: PlannerParams,
    rng: np.random.Generator,
    should_stop: StopFn | None = None,
    progress: StageProgress | None = None,
    context: PlanningContext | None = None,
) -> tuple[PlanResult, PlanningContext]:
    """Plan the team's paths; returns the result and the context (reusable for baselines)."""
    t0 = time.perf_counter()
    ctx = context if context is not None else make_context(world, params)
    if progress:
        progress("seeding UAV routes", 0.0)
    initial = best_seed(ctx, rng)
    chains = [Chain(u.start_enu_m, u.end_enu_m, ctx.rules.alt_min_agl_m, ctx.rules.alt_max_agl_m) for u in _uavs(ctx)]
    counts = [chain_ops.sample_plan(cp, params.uav_sample_spacing_m) for cp in initial]
    objective = make_objective(ctx, initial, counts)
    result = adam_optimise(
        chains,
        initial,
        objective,
        lambda cps: all(c.ok for c in check_paths(ctx, cps)),
        params.adam,
        should_stop,
        (lambda f: progress("optimising paths", f)) if progress else None,
    )
    return finish(ctx, "risk", result.control_points, t0, result.stopped_early, result.iterations), ctx


def _uavs(ctx: PlanningContext) -> tuple[UavSpec, ...]:
    return ctx.world.scenario.uav_team.uavs


def check_paths(ctx: PlanningContext, control_points: list[FloatArray]) -> list[PathCheck]:
    """Exact checks of every path against the rules and its own budget."""
    s = ctx.world.scenario
    return [check_path(u, cp, ctx.rules, s.terrain, s.wind) for u, cp in zip(_uavs(ctx), control_points, strict=True)]


def finish(
    ctx: PlanningContext, method: str, control_points: list[FloatArray], t0: float, stopped: bool, iterations: int
) -> PlanResult:
    """Check every path exactly, stagger the launches so the team stays apart and wrap up (the risk is computed
    when first read); an unsafe plan is an error, never returned (:class:`SortieTooLongError` when only air
    time is short)."""
    checks = check_paths(ctx, control_points)
    bad = [f"{c.uav_id}: {'; '.join(c.problems)}" for c in checks if not c.ok]
    if bad:
        message = f"{method} plan failed its safety checks: " + " | ".join(bad)
        if all(c.ok or (c.over_air_time and len(c.problems) == 1) for c in checks):
            factors = {c.uav_id: c.air_time_budget_s / c.sortie_time_s for c in checks if not c.ok}
            raise SortieTooLongError(message, factors)
        raise NoFeasiblePathError(message)
    s = ctx.world.scenario
    delays = launch_delays(ctx, checks)
    paths = tuple(
        UavPath(u.uav_id, cp, u.speed_m_s, u.launch_delay_s + d, s.wind, u.limits)
        for u, cp, d in zip(_uavs(ctx), control_points, delays, strict=True)
    )
    elapsed = time.perf_counter() - t0
    risk = partial(paths_risk, ctx, [p.control_points_m for p in paths])
    return PlanResult(method, paths, risk, ctx.risk_model.no_uav_risk, elapsed, stopped, iterations, tuple(checks))


def launch_delays(ctx: PlanningContext, checks: list[PathCheck]) -> list[float]:
    """Each UAV's launch after the first one's, staggered so that no two sorties come too close."""
    s = ctx.world.scenario
    tracks = []
    for u, c in zip(_uavs(ctx), checks, strict=True):
        if c.timing is None:
            raise NoFeasiblePathError(f"{u.uav_id}: path was not timed")
        amsl = np.column_stack(
            [c.dense_points[:, :2], s.terrain.elevation_at(c.dense_points[:, :2]) + c.dense_points[:, 2]]
        )
        ground = (float(amsl[0, 2] - c.dense_points[0, 2]), float(amsl[-1, 2] - c.dense_points[-1, 2]))
        tracks.append(flight_track(u.uav_id, amsl, c.timing.times_s, c.timing.landing_s, ground, u.limits))
    return stagger_launches(tracks, s.uav_team.launch_interval_s)


def gp_samples(control_points: list[Tensor], counts: list[Tensor]) -> tuple[Tensor, Tensor]:
    """All UAVs' GP samples and the path length each stands for."""
    if not control_points:
        return torch.zeros((0, 3), dtype=torch.float64), torch.zeros(0, dtype=torch.float64)
    parts = [chain_ops.sample(cp, n) for cp, n in zip(control_points, counts, strict=True)]
    return torch.cat([p for p, _ in parts]), torch.cat([d for _, d in parts])


def paths_risk(ctx: PlanningContext, control_points: list[FloatArray]) -> float:
    """Risk of fixed paths (sampled every ``uav_sample_spacing_m``), for comparing plans."""
    spacing = ctx.params.uav_sample_spacing_m
    counts = [chain_ops.sample_plan(cp, spacing) for cp in control_points]
    with torch.no_grad():
        pts, ds = gp_samples([torch.tensor(cp) for cp in control_points], counts)
        return float(ctx.risk_model.risk(pts, ds))


def make_objective(
    ctx: PlanningContext,
    initial: list[FloatArray],
    counts: list[Tensor],
    value: Callable[[list[Tensor]], Tensor] | None = None,
) -> Callable[[list[Tensor]], tuple[Tensor, Tensor]]:
    """``F = V + a_S bending + a_T mean relu(kappa r_min - 1) + a_L sum relu(L / L_cap - 1)^2
    + a_N (no-fly + area penalties)``, ``V`` the plan's value to minimise (default: the GP risk ``R / R_0``).
    The first three are the score the best iterate is chosen by (turns tighter than ``min_turn_radius_m``
    count against a plan); the last two only steer toward feasibility, which the exact checks decide.

    ``L_cap`` is the budget times ``length_target_fraction``, divided by the terrain factor (flown 3-D length
    over ``(x, y, agl)`` length) of the initial path, so the cap holds for the path as flown.
    """
    p = ctx.params
    terrain = ctx.world.scenario.terrain
    caps = []
    for u, cp in zip(_uavs(ctx), initial, strict=True):
        flown = flown_length_m(cp, terrain)
        planar = float(chain_ops.arc_length(torch.tensor(cp)))
        caps.append(budget_cap_m(u.path_length_budget_m) * p.length_target_fraction * planar / max(flown, 1e-9))
    centres = torch.tensor(ctx.rules.centres_m)
    radii = torch.tensor(ctx.rules.radii_m)
    x_min, x_max, y_min, y_max = ctx.rules.extent_m
    margin = ctx.rules.margin_m
    r0 = ctx.risk_model.no_uav_risk

    dense_counts = [3 * n for n in counts]  # safety penalties look more closely than the GP needs to

    def gp_risk(cps: list[Tensor]) -> Tensor:
        pts, ds = gp_samples(cps, counts)
        return ctx.risk_model.risk(pts, ds) / r0

    plan_value = value if value is not None else gp_risk

    def objective(cps: list[Tensor]) -> tuple[Tensor, Tensor]:
        risk = plan_value(cps)
        length = torch.stack([chain_ops.arc_length(cp) for cp in cps])
        length_pen = torch.sum(torch.relu(length / torch.tensor(caps) - 1.0) ** 2)
        xy = gp_samples(cps, dense_counts)[0][:, :2]
        pen = torch.sum(torch.relu(torch.tensor([x_min + margin, y_min + margin]) - xy) ** 2)
        pen = pen + torch.sum(torch.relu(xy - torch.tensor([x_max - margin, y_max - margin])) ** 2)
        if len(radii):
            d = torch.cdist(xy, centres) - radii
            pen = pen + torch.sum(torch.relu(margin - d) ** 2)
        smooth = sum(chain_ops.bending_energy(cp) / (cap * cap) for cp, cap in zip(cps, caps, strict=True))
        kappa = torch.cat([chain_ops.curvature(cp, n) for cp, n in zip(cps, counts, strict=True)])
        turn = torch.mean(torch.relu(kappa * p.min_turn_radius_m - 1.0))  # linear: a cusp must not swamp the rest
        score = risk + p.alpha_smooth * smooth + p.alpha_turn * turn
        penalties = p.alpha_length * length_pen + p.alpha_nfz * pen / (margin * margin)
        return score + penalties, score

    return objective


def seed_for_altitude(ctx: PlanningContext, alt_agl_m: float, rng: np.random.Generator) -> list[FloatArray]:
    """Initial control polygons at ``alt_agl_m``: orienteering through high-value sites, made safe.

    Sites start one camera swath apart; while the routes leave more than a fifth of the team's budget
    unused (all sites visited), the spacing is tightened so the UAVs fly their whole endurance.
    """
    p = ctx.params
    s = ctx.world.scenario
    spacing = p.seeding.site_spacing_m or swath_m(alt_agl_m, p.sensor.camera_fov_deg)
    value = ctx.heatmap.probability * ctx.risk_model.variance_map(
        torch.zeros((0, 3), dtype=torch.float64), torch.zeros(0, dtype=torch.float64)
    )
    starts = np.array([u.start_enu_m for u in s.uav_team.uavs])
    ends = np.array([u.end_enu_m for u in s.uav_team.uavs])
    budgets = np.array([u.path_length_budget_m for u in s.uav_team.uavs])
    fill = p.seeding.budget_fill
    for _ in range(4):
        sites, values = select_sites(value, s.grid, spacing, _inset(ctx.rules), p.seeding.max_sites)
        routes = team_routes(starts, ends, budgets * fill, sites, values)
        used = sum(float(np.linalg.norm(np.diff(r, axis=0), axis=1).sum()) for r in routes)
        if used >= 0.8 * fill * budgets.sum() or spacing < 0.3 * swath_m(alt_agl_m, p.sensor.camera_fov_deg):
            break
        spacing *= 0.75
    for _ in range(6):
        cps = [_safe_chain(ctx, r, alt_agl_m, rng) for r in routes]
        if all(c.ok for c in check_paths(ctx, cps)):
            return cps
        fill *= 0.85
        routes = team_routes(starts, ends, budgets * fill, sites, values)
    raise NoFeasiblePathError(f"could not build initial routes within the budgets at {alt_agl_m} m AGL")


def best_seed(ctx: PlanningContext, rng: np.random.Generator) -> list[FloatArray]:
    """The lowest-risk seed over the configured altitudes."""
    best: tuple[float, list[FloatArray]] | None = None
    lo, hi = ctx.rules.alt_min_agl_m, ctx.rules.alt_max_agl_m
    for alt in ctx.params.seed_altitudes_m:
        cps = seed_for_altitude(ctx, float(np.clip(alt, lo, hi)), rng)
        r = paths_risk(ctx, cps)
        if best is None or r < best[0]:
            best = (r, cps)
    assert best is not None
    return best[1]


def _safe_chain(ctx: PlanningContext, route_xy: FloatArray, alt_agl_m: float, rng: np.random.Generator) -> FloatArray:
    pts = np.column_stack([route_xy, np.full(len(route_xy), alt_agl_m)])
    safe = detour_polyline(pts, ctx.rules, ctx.params.rrt, rng)
    return fit_chain(safe, ctx.rules, ctx.params.segment_length_m)


def _inset(rules: FlightRules) -> FlightRules:
    """Rules with a wider margin, for choosing sites a path can reach and leave smoothly."""
    return replace(rules, margin_m=2.0 * rules.margin_m)
