"""Sorties inside the endurance: length budgets from air time, and planning until every sortie fits.

The planners budget path *length*; a vehicle's limit is *air time* (``endurance_s`` less its reserve) in the
wind. :func:`with_sortie_budgets` turns the one into the other with the bound of :mod:`planner.flight` (level
flight, after a takeoff climb and a landing descent at ``ref_alt_agl_m``). What the bound cannot know (a
multirotor slowing for steep terrain, a higher first or last height) the final check measures; where a sortie
still comes out long, :func:`fit_sorties` plans again with that UAV's length budget cut by the shortfall.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from planner.errors import InfeasibleRequestError, NoFeasiblePathError, SortieTooLongError
from planner.flight import Wind, path_length_budget_m
from planner.scenario import Scenario, UavSpec

if TYPE_CHECKING:  # the context pulls in torch; budgets are needed where it is not loaded
    from planner.context import PlanningContext
    from planner.plan import PlanResult

FIT_ATTEMPTS = 4
FIT_MARGIN = 0.985


def sortie_length_budget_m(uav: UavSpec, wind: Wind, ref_alt_agl_m: float) -> float:
    """The path length ``uav`` may plan so that its sortie fits its air-time budget in ``wind`` (its own
    ``path_length_budget_m`` if shorter). Raises, naming the UAV and the figures, when no path fits."""
    if not np.isfinite(uav.endurance_s):
        return uav.path_length_budget_m
    lim = uav.limits
    vertical_s = ref_alt_agl_m / lim.max_climb_m_s + ref_alt_agl_m / lim.max_descent_m_s
    level_s = uav.air_time_budget_s - vertical_s
    straight_m = float(np.linalg.norm(uav.end_enu_m - uav.start_enu_m))
    length = path_length_budget_m(level_s, uav.speed_m_s, wind, uav.start_enu_m, uav.end_enu_m, uav.uav_id)
    if level_s <= 0 or length < straight_m:
        raise InfeasibleRequestError(
            "endurance_s",
            f"UAV {uav.uav_id!r}: {uav.air_time_budget_s:.0f} s of air time (endurance {uav.endurance_s:.0f} s less "
            f"{100 * uav.reserve_fraction:g} % reserve) cannot fly from launch to recovery ({straight_m:.0f} m) in a "
            f"{wind.speed_m_s:g} m/s wind",
        )
    return min(uav.path_length_budget_m, length)


def with_sortie_budgets(scenario: Scenario, ref_alt_agl_m: float | None = None) -> Scenario:
    """``scenario`` with each UAV's length budget cut to what its air time allows in the scenario's wind
    (``ref_alt_agl_m`` defaults to the middle of the altitude band)."""
    team = scenario.uav_team
    h = ref_alt_agl_m if ref_alt_agl_m is not None else 0.5 * (team.alt_min_agl_m + team.alt_max_agl_m)
    uavs = tuple(replace(u, path_length_budget_m=sortie_length_budget_m(u, scenario.wind, h)) for u in team.uavs)
    return replace(scenario, uav_team=replace(team, uavs=uavs))


def shrink_budgets(ctx: PlanningContext, factors: dict[str, float]) -> PlanningContext:
    """``ctx`` with the named UAVs' length budgets multiplied by their factors (and a small margin)."""
    s = ctx.world.scenario
    uavs = tuple(
        replace(u, path_length_budget_m=u.path_length_budget_m * factors[u.uav_id] * FIT_MARGIN)
        if u.uav_id in factors
        else u
        for u in s.uav_team.uavs
    )
    scenario = replace(s, uav_team=replace(s.uav_team, uavs=uavs))
    return replace(ctx, world=replace(ctx.world, scenario=scenario))


def fit_sorties(ctx: PlanningContext, plan: Callable[[PlanningContext], PlanResult]) -> PlanResult:
    """``plan(ctx)``, planned again with shorter length budgets while some sortie outlasts its air time."""
    last: SortieTooLongError | None = None
    for _ in range(FIT_ATTEMPTS):
        try:
            return plan(ctx)
        except SortieTooLongError as err:
            last = err
            ctx = shrink_budgets(ctx, err.factors)
    raise NoFeasiblePathError(f"sorties still too long after {FIT_ATTEMPTS} attempts: {last}")
