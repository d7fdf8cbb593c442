"""Builds the planner's world from configuration: terrain source, scenario, planning inputs and lost-person
model."""

from __future__ import annotations

import logging

import numpy as np

from gcs.config.scenario import LostPersonConfig, ScenarioConfig
from gcs.errors import ConfigError, DemError
from gcs.geo.dem import read_dem_file
from gcs.geo.geodetic import LocalFrame
from gcs.planning.types import PlanningInputs
from planner.errors import InfeasibleRequestError, InvalidScenarioError
from planner.lost_person import DynamicWalkerModel, LostPersonModel, RingDistanceModel
from planner.scenario import Scenario
from planner.searcher import SearcherParams
from planner.sortie import with_sortie_budgets
from planner.synthetic_terrain import generate_terrain
from planner.terrain import Terrain
from planner.world import WorldParams

logger = logging.getLogger(__name__)


def build_terrain(cfg: ScenarioConfig, frame: LocalFrame) -> Terrain:
    """Synthetic landscape from its seed, or the configured GeoTIFF resampled onto the grid."""
    t = cfg.terrain
    if t.source == "geotiff":
        logger.info("reading DEM %s", t.geotiff_path)
        try:
            return read_dem_file(t.geotiff_path, cfg.grid, frame, t.vertical_datum)
        except DemError as err:
            raise ConfigError("terrain.geotiff_path", str(err)) from None
    return generate_terrain(cfg.grid, t.synthetic, np.random.default_rng(t.seed))


def build_scenario(cfg: ScenarioConfig, terrain: Terrain | None = None) -> Scenario:
    """The :class:`Scenario` described by ``cfg`` (terrain built unless given)."""
    terrain = terrain if terrain is not None else build_terrain(cfg, LocalFrame(cfg.origin))
    try:
        scenario = Scenario(
            name=cfg.name,
            origin=cfg.origin,
            terrain=terrain,
            lkp_enu_m=np.asarray(cfg.lost_person.lkp_enu_m),
            sectors=cfg.sectors,
            no_fly_zones=cfg.no_fly_zones,
            uav_team=cfg.uav_team,
            timing=cfg.timing,
            wind=cfg.wind,
        )
        return with_sortie_budgets(scenario)
    except (InvalidScenarioError, InfeasibleRequestError) as err:
        raise ConfigError(err.field, str(err).split(": ", 1)[-1]) from None


def planning_inputs(cfg: ScenarioConfig, terrain: Terrain | None = None) -> PlanningInputs:
    """What planning needs of ``cfg``: its scenario (terrain built unless given) and world parameters."""
    return PlanningInputs(build_scenario(cfg, terrain), cfg.lost_person, cfg.searchers)


def make_lost_person_model(cfg: LostPersonConfig) -> LostPersonModel:
    """The configured model; every implementation satisfies :class:`LostPersonModel`."""
    if cfg.model == "ring":
        if cfg.ring is None:
            raise ConfigError("lost_person.ring.distance_quantiles_km", "required for model = 'ring'")
        return RingDistanceModel(cfg.ring)
    return DynamicWalkerModel(cfg.dynamic)


def world_params(lp: LostPersonConfig, searchers: SearcherParams) -> WorldParams:
    """The world simulation's parameters: the lost-person Monte Carlo's and the searchers'."""
    return WorldParams(lp.walkers, lp.snapshot_interval_s, lp.heatmap_smooth_sigma_cells, searchers)
