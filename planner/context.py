"""What every planner of one incident shares: flight rules, the planning heatmap and the risk model."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.belief_update import observed_belief
from planner.errors import InfeasibleRequestError
from planner.grid import GridSpec
from planner.lost_person import Heatmap, WalkerTracks, heatmap_from_positions, window_positions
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


HEATMAP_BELIEF_WALKERS = 8_000  # walkers reweighted for an observed plan's heatmap (about 0.25 s on `wide`)


def planning_heatmap(world: WorldModel, params: PlannerParams) -> Heatmap:
    """The belief the UAVs plan against.

    Time-aware: the walkers' positions pooled over the UAVs' flight window, not a snapshot. Hedged: mixed
    (``isotropic_weight``) with its own azimuthal average around the LKP, which keeps the model's
    distance-from-LKP distribution but not its preferred directions, so a plan does not bet everything on
    the one model's valleys or ridges (real incidents combine several models for the same reason).

    With ``world.observed`` the window starts at its ``at_s`` and each walker counts with its weight after
    what was searched and the clues (:func:`planner.belief_update.observed_belief`, on at most
    ``HEATMAP_BELIEF_WALKERS`` walkers, evenly picked): the map the patterns' centroid datum and the risk
    model read is then the updated belief, as the ``pos`` planner's particles are.
    """
    s = world.scenario
    start = s.timing.search_start_s if world.observed is None else world.observed.at_s
    flight_s = max((u.path_length_budget_m / u.speed_m_s for u in s.uav_team.uavs), default=0.0)
    end = start + flight_s if params.time_aware_heatmap else start
    walkers, weights = _belief_walkers(world)
    positions = window_positions(walkers, start, end)
    if weights is not None:
        weights = np.tile(weights, len(positions) // walkers.n_walkers)
    model = heatmap_from_positions(s.grid, positions, params.smooth_sigma_cells, weights)
    w = params.isotropic_weight
    if w <= 0:
        return model
    radial = isotropic_heatmap(s.grid, np.asarray(positions, dtype=np.float64), s.lkp_enu_m, weights)
    mixed = (1.0 - w) * model.absolute() + w * radial.absolute()
    return Heatmap(s.grid, mixed / mixed.sum(), 1.0 - float(mixed.sum()), model.n_walkers)


def _belief_walkers(world: WorldModel) -> tuple[WalkerTracks, FloatArray | None]:
    """The walkers and their weights (``None``: equal) the planning heatmap is built from."""
    if world.observed is None:
        return world.walkers, None
    every = world.walkers
    step = max(1, -(-every.n_walkers // HEATMAP_BELIEF_WALKERS))
    walkers = every.subset(np.arange(0, every.n_walkers, step))
    belief = observed_belief(walkers, world.observed, world.scenario.timing.search_start_s)
    return walkers, belief.weights


def isotropic_heatmap(
    grid: GridSpec, positions_enu_m: FloatArray, lkp_enu_m: FloatArray, weights: FloatArray | None = None
) -> Heatmap:
    """The azimuthal average of the walkers (each with its weight, if given) around the LKP: each cell gets
    the mass of its distance ring spread evenly over the ring's area."""
    dr = grid.resolution_m
    r = np.linalg.norm(positions_enu_m - lkp_enu_m, axis=1)
    n_bins = int(np.ceil(r.max() / dr)) + 2
    w = np.ones(len(r)) if weights is None else np.asarray(weights, dtype=np.float64)
    mass = np.bincount(np.minimum((r / dr).astype(np.int64), n_bins - 1), weights=w, minlength=n_bins) / w.sum()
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
