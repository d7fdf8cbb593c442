"""The scenario sections: ``[scenario]``, ``[area]``, ``[terrain]``, ``[lost_person]``, ``[searchers]``,
``[[sectors]]``, ``[[no_fly_zones]]`` and ``[uav]``."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from gcs.config.reader import TableReader, non_negative, positive
from gcs.errors import ConfigError
from planner.flight import VehicleLimits, Wind
from planner.grid import GridSpec
from planner.lost_person.ring import RingDistanceParams
from planner.params import DynamicWalkerParams
from planner.scenario import GeoOrigin, NoFlyZone, SearchTiming, Sector, UavSpec, UavTeam
from planner.searcher import SearcherParams
from planner.synthetic_terrain import SyntheticTerrainParams


@dataclass(frozen=True, slots=True)
class TerrainConfig:
    """Where the terrain comes from."""

    source: str
    geotiff_path: str
    vertical_datum: str
    seed: int
    synthetic: SyntheticTerrainParams


@dataclass(frozen=True, slots=True)
class LostPersonConfig:
    """Which lost-person model to run and how."""

    model: str
    lkp_enu_m: tuple[float, float]
    walkers: int
    seed: int
    snapshot_interval_s: float
    heatmap_smooth_sigma_cells: float
    dynamic: DynamicWalkerParams
    ring: RingDistanceParams | None


@dataclass(frozen=True, slots=True)
class UavDefaults:
    """``[uav]``'s per-vehicle values, for vehicles that set none of their own (``[[uav.vehicles]]``, and the
    daemon's ``[[fleet]]`` and Zenoh registrations): cruise airspeed, reserve share and airframe limits."""

    speed_m_s: float
    reserve_fraction: float
    limits: VehicleLimits


@dataclass(frozen=True, slots=True)
class ScenarioConfig:
    """Everything needed to build a :class:`planner.scenario.Scenario`.

    lanes_per_searcher: ``[searchers] lanes_per_searcher``, for sectors (here or over Zenoh) that set none.
    uav_defaults: ``[uav]``'s speed, reserve and limits (what the daemon's vehicles fly with).
    """

    name: str
    origin: GeoOrigin
    grid: GridSpec
    timing: SearchTiming
    terrain: TerrainConfig
    lost_person: LostPersonConfig
    searchers: SearcherParams
    sectors: tuple[Sector, ...]
    no_fly_zones: tuple[NoFlyZone, ...]
    uav_team: UavTeam
    lanes_per_searcher: int
    wind: Wind
    uav_defaults: UavDefaults


def parse_scenario(root: TableReader) -> ScenarioConfig:
    scen, area = root.table("scenario"), root.table("area")
    with scen.building():
        origin = GeoOrigin(scen.number("origin_lat_deg", "deg"), scen.number("origin_lon_deg", "deg"))
        timing = SearchTiming(
            scen.number("search_start_s", "s", non_negative, ">= 0"),
            scen.number("search_duration_s", "s", positive, "> 0"),
        )
        wind = Wind(scen.number("wind_speed_m_s", "m/s", non_negative, ">= 0"), scen.number("wind_from_deg", "deg"))
    with area.building():
        grid = GridSpec.from_extent(
            area.number("size_x_m", "m", positive, "> 0"),
            area.number("size_y_m", "m", positive, "> 0"),
            area.number("resolution_m", "m", positive, "> 0"),
        )
    lanes = root.table("searchers").integer("lanes_per_searcher", 1)
    if grid.n_cells > 4_000_000:
        raise ConfigError("area.resolution_m", f"grid of {grid.n_x} x {grid.n_y} cells exceeds 4,000,000 cells")
    uav = root.table("uav")
    uav_defaults = _parse_uav_defaults(uav)
    return ScenarioConfig(
        name=scen.text("name"),
        origin=origin,
        grid=grid,
        timing=timing,
        terrain=_parse_terrain(root.table("terrain")),
        lost_person=_parse_lost_person(root.table("lost_person")),
        searchers=_parse_searchers(root.table("searchers")),
        sectors=tuple(_parse_sector(r, lanes) for r in root.tables("sectors", _SECTOR_FIELDS)),
        lanes_per_searcher=lanes,
        no_fly_zones=tuple(_parse_no_fly(r) for r in root.tables("no_fly_zones", _NO_FLY_FIELDS)),
        uav_team=_parse_uav_team(uav, uav_defaults, _staging(scen)),
        wind=wind,
        uav_defaults=uav_defaults,
    )


def _staging(scen: TableReader) -> tuple[float, float] | None:
    return scen.point("staging_enu_m") if scen.raw("staging_enu_m") else None


def _parse_terrain(t: TableReader) -> TerrainConfig:
    source = t.text("source", ("synthetic", "geotiff"))
    path = t.text("geotiff_path")
    if source == "geotiff" and not path:
        raise ConfigError(t.key("geotiff_path"), "must name a GeoTIFF file when source = 'geotiff'")
    with t.building():
        synthetic = SyntheticTerrainParams(
            base_elevation_amsl_m=t.number("base_elevation_amsl_m", "m"),
            relief_m=t.number("relief_m", "m", non_negative, ">= 0"),
            spectral_exponent=t.number("spectral_exponent", "(dimensionless)"),
            feature_size_m=t.number("feature_size_m", "m", positive, "> 0"),
        )
    return TerrainConfig(source, path, t.text("vertical_datum"), t.integer("seed"), synthetic)


def _parse_lost_person(lp: TableReader) -> LostPersonConfig:
    model = lp.text("model", ("dynamic", "ring"))
    d, r = lp.table("dynamic"), lp.table("ring")
    with d.building():
        dynamic = DynamicWalkerParams(
            mass_kg=d.number("mass_kg", "kg", positive, "> 0"),
            friction=d.number("friction", "kg/m", non_negative, ">= 0"),
            self_acceleration=d.number("self_acceleration", "kg/s"),
            alpha=d.number("alpha", "N"),
            beta=d.number("beta", "N s^0.5", non_negative, ">= 0"),
            time_step_s=d.number("time_step_s", "s", positive, "> 0"),
            mobile_time_scale_s=d.number("mobile_time_scale_s", "s", non_negative, ">= 0"),
            mobile_time_shape=d.number("mobile_time_shape", "(dimensionless)", positive, "> 0"),
        )
    ring = None
    if model == "ring" or r.raw("distance_quantiles_km"):
        with r.building():
            ring = RingDistanceParams(
                distance_quantiles_km=r.numbers("distance_quantiles_km", "km"),
                mobile_time_scale_s=r.number("mobile_time_scale_s", "s", positive, "> 0"),
                mobile_time_shape=r.number("mobile_time_shape", "(dimensionless)", positive, "> 0"),
                max_speed_m_s=r.number("max_speed_m_s", "m/s", positive, "> 0"),
                heading_sigma_rad=r.number("heading_sigma_rad", "rad", non_negative, ">= 0"),
                path_steps=r.integer("path_steps", 2),
                downhill_bias=r.number("downhill_bias", "(dimensionless)"),
            )
    return LostPersonConfig(
        model=model,
        lkp_enu_m=lp.point("lkp_enu_m"),
        walkers=lp.integer("walkers", 1),
        seed=lp.integer("seed"),
        snapshot_interval_s=lp.number("snapshot_interval_s", "s", positive, "> 0"),
        heatmap_smooth_sigma_cells=lp.number("heatmap_smooth_sigma_cells", "cells", non_negative, ">= 0"),
        dynamic=dynamic,
        ring=ring,
    )


def _parse_searchers(s: TableReader) -> SearcherParams:
    with s.building():
        return SearcherParams(
            time_step_s=s.number("time_step_s", "s", positive, "> 0"),
            capture_radius_m=s.number("capture_radius_m", "m", positive, "> 0"),
            gradient_on_slope_deg=s.number("gradient_on_slope_deg", "deg"),
            gradient_off_slope_deg=s.number("gradient_off_slope_deg", "deg"),
            downhill_push=s.number("downhill_push", "(dimensionless)", non_negative, ">= 0"),
            stuck_time_s=s.number("stuck_time_s", "s", non_negative, ">= 0"),
            tenacity_deg_per_min=s.number("tenacity_deg_per_min", "deg/min", non_negative, ">= 0"),
            slope_speed=s.flag("slope_speed"),
            max_duration_s=s.number("max_duration_s", "s", positive, "> 0"),
        )


_SECTOR_FIELDS = {
    "sector_id", "polygon_enu_m", "entry_enu_m", "exit_enu_m",
    "searcher_count", "searcher_speed_m_s", "lanes_per_searcher",
}  # fmt: skip


_NO_FLY_FIELDS = {"zone_id", "centre_enu_m", "radius_m"}


# The airframe limits (planner.flight.VehicleLimits), keys of [uav] and of each vehicle (which override [uav]'s)
LIMIT_FIELDS = ("min_turn_radius_m", "max_climb_m_s", "max_descent_m_s", "min_separation_m",
                "min_vertical_separation_m")  # fmt: skip
_VEHICLE_FIELDS = {
    "uav_id", "start_enu_m", "end_enu_m", "launch_enu_m", "recovery_enu_m", "path_length_budget_m",
    "endurance_s", "speed_m_s", "reserve_fraction", *LIMIT_FIELDS,
}  # fmt: skip


def limit_unit(name: str) -> str:
    return "m" if name.endswith("_m") else "m/s"


def own_limits(v: TableReader, defaults: VehicleLimits) -> VehicleLimits:
    """``defaults`` with the limit keys ``v`` sets (each checked by :class:`VehicleLimits`, named under ``v``)."""
    with v.building():
        own = {k: v.number(k, limit_unit(k)) for k in LIMIT_FIELDS if k in v.data}
        return replace(defaults, **own)


def _parse_sector(s: TableReader, default_lanes: int) -> Sector:
    with s.building():
        return Sector(
            sector_id=s.text("sector_id"),
            polygon_enu_m=np.asarray(s.polygon("polygon_enu_m")),
            entry_enu_m=np.asarray(s.point("entry_enu_m")),
            exit_enu_m=np.asarray(s.point("exit_enu_m")),
            searcher_count=s.integer("searcher_count"),
            searcher_speed_m_s=s.number("searcher_speed_m_s", "m/s", positive, "> 0"),
            lanes_per_searcher=s.integer("lanes_per_searcher", 1) if "lanes_per_searcher" in s.data else default_lanes,
        )


def _parse_no_fly(z: TableReader) -> NoFlyZone:
    with z.building():
        return NoFlyZone(z.text("zone_id"), np.asarray(z.point("centre_enu_m")), z.number("radius_m", "m"))


def _parse_uav_defaults(u: TableReader) -> UavDefaults:
    speed = u.number("speed_m_s", "m/s", positive, "> 0")
    reserve = u.number("reserve_fraction", "(fraction)", lambda x: 0 <= x < 1, "in [0, 1)")
    with u.building():
        limits = VehicleLimits(**{k: u.number(k, limit_unit(k)) for k in LIMIT_FIELDS})
    return UavDefaults(speed, reserve, limits)


def _parse_uav_team(u: TableReader, defaults: UavDefaults, staging: tuple[float, float] | None) -> UavTeam:
    vehicles = [_parse_vehicle(v, defaults, staging) for v in u.tables("vehicles", _VEHICLE_FIELDS)]
    with u.building():
        return UavTeam(
            uavs=tuple(vehicles),
            alt_min_agl_m=u.number("alt_min_agl_m", "m", positive, "> 0"),
            alt_max_agl_m=u.number("alt_max_agl_m", "m", positive, "> 0"),
            camera_fov_deg=u.number("camera_fov_deg", "deg", positive, "> 0"),
            launch_interval_s=u.number("launch_interval_s", "s", positive, "> 0"),
        )


def _parse_vehicle(v: TableReader, defaults: UavDefaults, staging: tuple[float, float] | None) -> UavSpec:
    """One ``[[uav.vehicles]]`` entry: launch (or start) at ``launch_enu_m``, else the staging point; recovery
    (or end) at ``recovery_enu_m``, else the launch point; at least one of endurance and length budget."""
    launch = _one_of(v, "launch_enu_m", "start_enu_m", staging)
    recovery = _one_of(v, "recovery_enu_m", "end_enu_m", launch)
    if launch is None:
        raise ConfigError(v.key("launch_enu_m"), "needs a launch point (or [scenario] staging_enu_m)")
    if not any(k in v.data for k in ("endurance_s", "path_length_budget_m")):
        raise ConfigError(v.key("endurance_s"), "needs endurance_s or path_length_budget_m (or both)")

    def number(name: str, unit: str, default: float) -> float:
        return v.number(name, unit, positive, "> 0") if name in v.data else default

    limits = own_limits(v, defaults.limits)
    with v.building():
        return UavSpec(
            uav_id=v.text("uav_id"),
            start_enu_m=np.asarray(launch),
            end_enu_m=np.asarray(recovery if recovery is not None else launch),
            speed_m_s=number("speed_m_s", "m/s", defaults.speed_m_s),
            path_length_budget_m=number("path_length_budget_m", "m", float("inf")),
            endurance_s=number("endurance_s", "s", float("inf")),
            reserve_fraction=v.number("reserve_fraction", "(fraction)") if "reserve_fraction" in v.data
            else defaults.reserve_fraction,
            limits=limits,
        )  # fmt: skip


def _one_of(v: TableReader, name: str, alias: str, default: tuple[float, float] | None) -> tuple[float, float] | None:
    if name in v.data and alias in v.data:
        raise ConfigError(v.key(name), f"set {name} or {alias}, not both (they are the same point)")
    for key in (name, alias):
        if key in v.data:
            return v.point(key)
    return default
