"""The one configuration loader: TOML files -> typed, validated dataclasses.

``config/default.toml`` is the schema (every key with its default). A scenario or user file overrides any
subset: tables merge key by key, arrays (including arrays of tables such as ``[[sectors]]``) replace the
default as a whole. Unknown keys are errors, because a mistyped safety limit must not silently fall back
to its default. Every error names the dotted key, the value received and the unit expected.
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from gcs.errors import ConfigError
from gcs.uplink.options import UploadOptions
from gcs.uplink.settings import MockFleetConfig, parse_mock_fleet, parse_uplink
from gcs.vehicles import VehicleConfig
from planner.errors import InvalidScenarioError
from planner.grid import GridSpec
from planner.lost_person import DynamicWalkerParams, RingDistanceParams
from planner.scenario import GeoOrigin, NoFlyZone, SearchTiming, Sector, UavSpec, UavTeam
from planner.searcher import SearcherParams
from planner.synthetic_terrain import SyntheticTerrainParams

CONFIG_DIR = Path(__file__).resolve().parent.parent / "config"
DEFAULT_CONFIG = CONFIG_DIR / "default.toml"
SCENARIO_DIR = CONFIG_DIR / "scenarios"
DEFAULT_SCENARIO = SCENARIO_DIR / "paper.toml"

T = TypeVar("T")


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
class ScenarioConfig:
    """Everything needed to build a :class:`planner.scenario.Scenario`."""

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


@dataclass(frozen=True, slots=True)
class AppConfig:
    """The whole configuration."""

    scenario: ScenarioConfig
    fleet: tuple[VehicleConfig, ...]
    source_paths: tuple[str, ...]
    uplink: UploadOptions = field(default_factory=UploadOptions)
    mock_fleet: MockFleetConfig = field(default_factory=lambda: MockFleetConfig(time_scale=10.0))


def load_config(*paths: Path | str) -> AppConfig:
    """Load ``default.toml`` and merge ``paths`` over it in order; validate everything."""
    merged = _read_toml(DEFAULT_CONFIG)
    schema = merged
    for path in paths:
        override = _read_toml(Path(path))
        _check_known(override, schema, "")
        merged = _merge(merged, override)
    return parse_config(merged, tuple(str(p) for p in paths))


def parse_config(data: dict[str, Any], source_paths: tuple[str, ...] = ()) -> AppConfig:
    """Validate an already merged configuration mapping."""
    root = _Reader(data, "")
    fleet = _parse_fleet(root)
    return AppConfig(
        scenario=_parse_scenario(root),
        fleet=fleet,
        source_paths=source_paths,
        uplink=parse_uplink(root.table("uplink")),
        mock_fleet=parse_mock_fleet(root.table("mock_fleet"), fleet),
    )


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        with path.open("rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise ConfigError("", f"config file {str(path)!r} does not exist") from None
    except tomllib.TOMLDecodeError as err:
        raise ConfigError("", f"{path}: not valid TOML: {err}") from None


def _check_known(override: dict[str, Any], schema: dict[str, Any], prefix: str) -> None:
    for key, value in override.items():
        dotted = f"{prefix}{key}"
        if key not in schema:
            raise ConfigError(dotted, f"unknown key (known here: {sorted(schema)})")
        if isinstance(value, dict) and isinstance(schema[key], dict):
            _check_known(value, schema[key], dotted + ".")


def _merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            out[key] = _merge(base[key], value)
        else:
            out[key] = value
    return out


class _Reader:
    """Typed access to one TOML table, with the dotted path for error messages."""

    def __init__(self, data: dict[str, Any], path: str) -> None:
        self.data = data
        self.path = path

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def raw(self, name: str) -> Any:
        if name not in self.data:
            raise ConfigError(self.key(name), "missing")
        return self.data[name]

    def table(self, name: str) -> _Reader:
        value = self.raw(name)
        if not isinstance(value, dict):
            raise ConfigError(self.key(name), f"must be a table, got {value!r}")
        return _Reader(value, self.key(name))

    def tables(self, name: str, fields: set[str]) -> list[_Reader]:
        value = self.raw(name)
        if not isinstance(value, list):
            raise ConfigError(self.key(name), f"must be an array of tables, got {value!r}")
        readers = []
        for i, item in enumerate(value):
            path = f"{self.key(name)}[{i}]"
            if not isinstance(item, dict):
                raise ConfigError(path, f"must be a table, got {item!r}")
            unknown = set(item) - fields
            if unknown:
                raise ConfigError(f"{path}.{sorted(unknown)[0]}", f"unknown key (known: {sorted(fields)})")
            readers.append(_Reader(item, path))
        return readers

    def number(self, name: str, unit: str, check: Callable[[float], bool] = np.isfinite, what: str = "") -> float:
        value = self.raw(name)
        if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
            raise ConfigError(self.key(name), f"must be a finite number in {unit}, got {value!r}")
        if not check(float(value)):
            raise ConfigError(self.key(name), f"must be {what} {unit}, got {value!r} {unit}")
        return float(value)

    def integer(self, name: str, minimum: int = 0) -> int:
        value = self.raw(name)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(self.key(name), f"must be an integer, got {value!r}")
        if value < minimum:
            raise ConfigError(self.key(name), f"must be >= {minimum}, got {value!r}")
        return value

    def text(self, name: str, choices: tuple[str, ...] | None = None) -> str:
        value = self.raw(name)
        if not isinstance(value, str):
            raise ConfigError(self.key(name), f"must be a string, got {value!r}")
        if choices is not None and value not in choices:
            raise ConfigError(self.key(name), f"must be one of {list(choices)}, got {value!r}")
        return value

    def flag(self, name: str) -> bool:
        value = self.raw(name)
        if not isinstance(value, bool):
            raise ConfigError(self.key(name), f"must be true or false, got {value!r}")
        return value

    def numbers(self, name: str, unit: str, length: int | None = None) -> tuple[float, ...]:
        value = self.raw(name)
        ok = isinstance(value, list) and all(
            isinstance(v, int | float) and not isinstance(v, bool) and np.isfinite(v) for v in value
        )
        if not ok or (length is not None and len(value) != length):
            shape = f"{length} " if length is not None else ""
            raise ConfigError(self.key(name), f"must be a list of {shape}finite numbers in {unit}, got {value!r}")
        return tuple(float(v) for v in value)

    def point(self, name: str) -> tuple[float, float]:
        x, y = self.numbers(name, "m", 2)
        return (x, y)

    def polygon(self, name: str) -> list[tuple[float, float]]:
        value = self.raw(name)
        if not isinstance(value, list) or not all(isinstance(v, list) and len(v) == 2 for v in value):
            raise ConfigError(self.key(name), f"must be a list of [x, y] pairs in m, got {value!r}")
        points = []
        for i, v in enumerate(value):
            if not all(isinstance(c, int | float) and not isinstance(c, bool) and np.isfinite(c) for c in v):
                raise ConfigError(f"{self.key(name)}[{i}]", f"must be finite numbers in m, got {v!r}")
            points.append((float(v[0]), float(v[1])))
        return points

    @contextmanager
    def building(self) -> Iterator[None]:
        """Turn a dataclass validation error into a ConfigError under this table's path."""
        try:
            yield
        except InvalidScenarioError as err:
            field = err.field
            key = field if ("." in field or not field) else self.key(field)
            raise ConfigError(key, str(err).split(": ", 1)[-1]) from None


def _positive(x: float) -> bool:
    return x > 0


def _non_negative(x: float) -> bool:
    return x >= 0


def _parse_scenario(root: _Reader) -> ScenarioConfig:
    scen, area = root.table("scenario"), root.table("area")
    with scen.building():
        origin = GeoOrigin(scen.number("origin_lat_deg", "deg"), scen.number("origin_lon_deg", "deg"))
        timing = SearchTiming(
            scen.number("search_start_s", "s", _non_negative, ">= 0"),
            scen.number("search_duration_s", "s", _positive, "> 0"),
        )
    with area.building():
        grid = GridSpec.from_extent(
            area.number("size_x_m", "m", _positive, "> 0"),
            area.number("size_y_m", "m", _positive, "> 0"),
            area.number("resolution_m", "m", _positive, "> 0"),
        )
    if grid.n_cells > 4_000_000:
        raise ConfigError("area.resolution_m", f"grid of {grid.n_x} x {grid.n_y} cells exceeds 4,000,000 cells")
    return ScenarioConfig(
        name=scen.text("name"),
        origin=origin,
        grid=grid,
        timing=timing,
        terrain=_parse_terrain(root.table("terrain")),
        lost_person=_parse_lost_person(root.table("lost_person")),
        searchers=_parse_searchers(root.table("searchers")),
        sectors=tuple(_parse_sector(r) for r in root.tables("sectors", _SECTOR_FIELDS)),
        no_fly_zones=tuple(_parse_no_fly(r) for r in root.tables("no_fly_zones", _NO_FLY_FIELDS)),
        uav_team=_parse_uav_team(root.table("uav")),
    )


def _parse_terrain(t: _Reader) -> TerrainConfig:
    source = t.text("source", ("synthetic", "geotiff"))
    path = t.text("geotiff_path")
    if source == "geotiff" and not path:
        raise ConfigError(t.key("geotiff_path"), "must name a GeoTIFF file when source = 'geotiff'")
    with t.building():
        synthetic = SyntheticTerrainParams(
            base_elevation_amsl_m=t.number("base_elevation_amsl_m", "m"),
            relief_m=t.number("relief_m", "m", _non_negative, ">= 0"),
            spectral_exponent=t.number("spectral_exponent", "(dimensionless)"),
            feature_size_m=t.number("feature_size_m", "m", _positive, "> 0"),
        )
    return TerrainConfig(source, path, t.text("vertical_datum"), t.integer("seed"), synthetic)


def _parse_lost_person(lp: _Reader) -> LostPersonConfig:
    model = lp.text("model", ("dynamic", "ring"))
    d, r = lp.table("dynamic"), lp.table("ring")
    with d.building():
        dynamic = DynamicWalkerParams(
            mass_kg=d.number("mass_kg", "kg", _positive, "> 0"),
            friction=d.number("friction", "kg/m", _non_negative, ">= 0"),
            self_acceleration=d.number("self_acceleration", "kg/s"),
            alpha=d.number("alpha", "N"),
            beta=d.number("beta", "N s^0.5", _non_negative, ">= 0"),
            time_step_s=d.number("time_step_s", "s", _positive, "> 0"),
            mobile_time_scale_s=d.number("mobile_time_scale_s", "s", _non_negative, ">= 0"),
            mobile_time_shape=d.number("mobile_time_shape", "(dimensionless)", _positive, "> 0"),
        )
    ring = None
    if model == "ring" or r.raw("distance_quantiles_km"):
        with r.building():
            ring = RingDistanceParams(
                distance_quantiles_km=r.numbers("distance_quantiles_km", "km"),
                mobile_time_scale_s=r.number("mobile_time_scale_s", "s", _positive, "> 0"),
                mobile_time_shape=r.number("mobile_time_shape", "(dimensionless)", _positive, "> 0"),
                max_speed_m_s=r.number("max_speed_m_s", "m/s", _positive, "> 0"),
                heading_sigma_rad=r.number("heading_sigma_rad", "rad", _non_negative, ">= 0"),
                path_steps=r.integer("path_steps", 2),
                downhill_bias=r.number("downhill_bias", "(dimensionless)"),
            )
    return LostPersonConfig(
        model=model,
        lkp_enu_m=lp.point("lkp_enu_m"),
        walkers=lp.integer("walkers", 1),
        seed=lp.integer("seed"),
        snapshot_interval_s=lp.number("snapshot_interval_s", "s", _positive, "> 0"),
        heatmap_smooth_sigma_cells=lp.number("heatmap_smooth_sigma_cells", "cells", _non_negative, ">= 0"),
        dynamic=dynamic,
        ring=ring,
    )


def _parse_searchers(s: _Reader) -> SearcherParams:
    with s.building():
        return SearcherParams(
            time_step_s=s.number("time_step_s", "s", _positive, "> 0"),
            capture_radius_m=s.number("capture_radius_m", "m", _positive, "> 0"),
            gradient_on_slope_deg=s.number("gradient_on_slope_deg", "deg"),
            gradient_off_slope_deg=s.number("gradient_off_slope_deg", "deg"),
            downhill_push=s.number("downhill_push", "(dimensionless)", _non_negative, ">= 0"),
            stuck_time_s=s.number("stuck_time_s", "s", _non_negative, ">= 0"),
            tenacity_deg_per_min=s.number("tenacity_deg_per_min", "deg/min", _non_negative, ">= 0"),
            slope_speed=s.flag("slope_speed"),
            max_duration_s=s.number("max_duration_s", "s", _positive, "> 0"),
        )


_SECTOR_FIELDS = {
    "sector_id", "polygon_enu_m", "entry_enu_m", "exit_enu_m",
    "searcher_count", "searcher_speed_m_s", "lanes_per_searcher",
}  # fmt: skip
_NO_FLY_FIELDS = {"zone_id", "centre_enu_m", "radius_m"}
_VEHICLE_FIELDS = {"uav_id", "start_enu_m", "end_enu_m", "path_length_budget_m", "speed_m_s"}


def _parse_sector(s: _Reader) -> Sector:
    with s.building():
        return Sector(
            sector_id=s.text("sector_id"),
            polygon_enu_m=np.asarray(s.polygon("polygon_enu_m")),
            entry_enu_m=np.asarray(s.point("entry_enu_m")),
            exit_enu_m=np.asarray(s.point("exit_enu_m")),
            searcher_count=s.integer("searcher_count"),
            searcher_speed_m_s=s.number("searcher_speed_m_s", "m/s", _positive, "> 0"),
            lanes_per_searcher=s.integer("lanes_per_searcher", 1) if "lanes_per_searcher" in s.data else 3,
        )


def _parse_no_fly(z: _Reader) -> NoFlyZone:
    with z.building():
        return NoFlyZone(z.text("zone_id"), np.asarray(z.point("centre_enu_m")), z.number("radius_m", "m"))


def _parse_uav_team(u: _Reader) -> UavTeam:
    default_speed = u.number("speed_m_s", "m/s", _positive, "> 0")
    vehicles = []
    for v in u.tables("vehicles", _VEHICLE_FIELDS):
        with v.building():
            vehicles.append(
                UavSpec(
                    uav_id=v.text("uav_id"),
                    start_enu_m=np.asarray(v.point("start_enu_m")),
                    end_enu_m=np.asarray(v.point("end_enu_m")),
                    speed_m_s=v.number("speed_m_s", "m/s", _positive, "> 0")
                    if "speed_m_s" in v.data
                    else default_speed,
                    path_length_budget_m=v.number("path_length_budget_m", "m", _positive, "> 0"),
                )
            )
    with u.building():
        return UavTeam(
            uavs=tuple(vehicles),
            alt_min_agl_m=u.number("alt_min_agl_m", "m", _positive, "> 0"),
            alt_max_agl_m=u.number("alt_max_agl_m", "m", _positive, "> 0"),
            camera_fov_deg=u.number("camera_fov_deg", "deg", _positive, "> 0"),
        )


_FLEET_FIELDS = {"uav_id", "connection_url", "system_id", "autopilot", "speed_m_s", "endurance_s"}


def _parse_fleet(root: _Reader) -> tuple[VehicleConfig, ...]:
    vehicles = []
    for v in root.tables("fleet", _FLEET_FIELDS):
        vehicles.append(
            VehicleConfig(
                uav_id=v.text("uav_id"),
                connection_url=v.text("connection_url"),
                system_id=v.integer("system_id", 1),
                autopilot=v.text("autopilot", ("px4", "ardupilot")),
                speed_m_s=v.number("speed_m_s", "m/s", _positive, "> 0") if "speed_m_s" in v.data else 8.0,
                endurance_s=v.number("endurance_s", "s", _positive, "> 0") if "endurance_s" in v.data else 1200.0,
            )
        )
    ids = [v.uav_id for v in vehicles]
    if len(ids) != len(set(ids)):
        raise ConfigError("fleet", f"uav_id values must be unique, got {ids}")
    return tuple(vehicles)
