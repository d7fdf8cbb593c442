"""What every planner of one incident shares: flight rules, the planning heatmap and the risk model."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.errors import InfeasibleRequestError
from planner.grid import GridSpec
from planner.lost_person import Heatmap, heatmap_from_positions, window_positions
from planner.params import PlannerParams
from planner.risk import RiskModel
from planner.safety import FlightRules
from planner.world import WorldModel

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PlanningContext:
    """One incident, ready to plan on."""

    world: WorldModel
    params: PlannerParams
    rules: FlightRules
    heatmap: Heatmap
    risk_model: RiskModel


def planning_heatmap(world: WorldModel, params: PlannerParams) -> Heatmap:
    """The belief the UAVs plan against.

    Time-aware: the walkers' positions pooled over the UAVs' flight window, not a snapshot. Hedged: mixed
    (``isotropic_weight``) with its own azimuthal average around the LKP, which keeps the model's
    distance-from-LKP distribution but not its preferred directions, so a plan does not bet everything on
    the one model's valleys or ridges (real incidents combine several models for the same reason).
    """
    s = world.scenario
    start = s.timing.search_start_s
    flight_s = max((u.path_length_budget_m / u.speed_m_s for u in s.uav_team.uavs), default=0.0)
    end = start + flight_s if params.time_aware_heatmap else start
    positions = window_positions(world.walkers, start, end)
    model = heatmap_from_positions(s.grid, positions, params.smooth_sigma_cells)
    w = params.isotropic_weight
    if w <= 0:
        return model
    radial = isotropic_heatmap(s.grid, np.asarray(positions, dtype=np.float64), s.lkp_enu_m)
    mixed = (1.0 - w) * model.absolute() + w * radial.absolute()
    return Heatmap(s.grid, mixed / mixed.sum(), 1.0 - float(mixed.sum()), model.n_walkers)


def isotropic_heatmap(grid: GridSpec, positions_enu_m: FloatArray, lkp_enu_m: FloatArray) -> Heatmap:
    """The azimuthal average of the walkers around the LKP: each cell gets the mass of its distance ring
    spread evenly over the ring's area."""
    dr = grid.resolution_m
    r = np.linalg.norm(positions_enu_m - lkp_enu_m, axis=1)
    n_bins = int(np.ceil(r.max() / dr)) + 2
    mass = np.bincount(np.minimum((r / dr).astype(np.int64), n_bins - 1), minlength=n_bins) / len(r)
    ring_area = np.pi * ((np.arange(n_bins) + 1.0) ** 2 - np.arange(n_bins) ** 2) * dr * dr
    rc = np.linalg.norm(grid.cell_centres_enu_m() - lkp_enu_m, axis=1)
    b = np.minimum((rc / dr).astype(np.int64), n_bins - 1)
    absolute = (mass[b] * grid.cell_area_m2 / ring_area[b]).reshape(grid.shape)
    inside = min(float(absolute.sum()), 1.0)
    return Heatmap(grid, absolute / absolute.sum(), 1.0 - inside, len(r))


def make_context(world: WorldModel, params: PlannerParams) -> PlanningContext:
    """Rules, heatmap and risk model (the searchers are factored here, once)."""
    rules = FlightRules.from_scenario(world.scenario, params.nfz_margin_m)
    validate_request(world, rules)
    heatmap = planning_heatmap(world, params)
    model = RiskModel(
        world.scenario.grid, heatmap.probability, world.searcher_tracks, params.sensor, params.risk, params.tiling
    )
    return PlanningContext(world, params, rules, heatmap, model)


def validate_request(world: WorldModel, rules: FlightRules) -> None:
    """Refuse requests no plan can satisfy, naming the vehicle and field."""
    for i, uav in enumerate(world.scenario.uav_team.uavs):
        for name in ("start_enu_m", "end_enu_m"):
            point = getattr(uav, name)
            clearance = float(rules.nfz_clearance_m(point[None])[0])
            if clearance < rules.margin_m:
                raise InfeasibleRequestError(
                    f"uav.vehicles[{i}].{name}",
                    f"UAV {uav.uav_id!r}: {point.tolist()} m is inside (or within {rules.margin_m} m of) a no-fly zone",
                )
        straight = float(np.linalg.norm(uav.end_enu_m - uav.start_enu_m))
        if uav.path_length_budget_m < straight:
            raise InfeasibleRequestError(
                f"uav.vehicles[{i}].path_length_budget_m",
                f"UAV {uav.uav_id!r}: budget {uav.path_length_budget_m:.0f} m is shorter than the "
                f"{straight:.0f} m straight line from start to end",
            )
