"""The one configuration loader: TOML files -> typed, validated dataclasses.

``config/default.toml`` is the schema (every key with its default). A scenario or user file overrides any
subset: tables merge key by key, arrays (including arrays of tables such as ``[[sectors]]``) replace the
default as a whole. Unknown keys are errors, because a mistyped safety limit must not silently fall back
to its default. Every error names the dotted key, the value received and the unit expected.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from gcs.errors import ConfigError
from gcs.mission import MissionParams
from gcs.uplink.options import UploadOptions
from gcs.uplink.settings import MockFleetConfig, parse_mock_fleet, parse_uplink
from gcs.vehicles import VehicleConfig
from planner.errors import InvalidScenarioError
from planner.evaluate import DetectionParams
from planner.grid import GridSpec
from planner.lost_person.agent import AgentParams
from planner.lost_person.ring import RingDistanceParams
from planner.params import AdamParams, DynamicWalkerParams, PlannerParams, RiskParams, SensorParams, TilingParams
from planner.scenario import GeoOrigin, NoFlyZone, SearchTiming, Sector, UavSpec, UavTeam
from planner.searcher import SearcherParams
from planner.seeding import SeedParams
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
class EvaluationConfig:
    """How plans are judged: which lost-person model simulates the people, how many, detection."""

    lost_person_model: str
    people: int
    seed: int
    detection: DetectionParams
    agent: AgentParams


@dataclass(frozen=True, slots=True)
class AppConfig:
    """The whole configuration."""

    scenario: ScenarioConfig
    fleet: tuple[VehicleConfig, ...]
    planner: PlannerParams
    planner_seed: int
    evaluation: EvaluationConfig
    source_paths: tuple[str, ...]
    service: ServiceConfig
    zenoh: ZenohConfig
    client: ClientConfig
    mission: MissionParams = MissionParams()
    uplink: UploadOptions = field(default_factory=UploadOptions)
    mock_fleet: MockFleetConfig = field(default_factory=lambda: MockFleetConfig(time_scale=10.0))


def load_config(*paths: Path | str, overrides: dict[str, Any] | None = None) -> AppConfig:
    """Load ``default.toml`` and merge ``paths`` over it in order, then ``overrides`` (a nested mapping, e.g.
    from command-line flags); validate everything."""
    merged = _read_toml(DEFAULT_CONFIG)
    schema = merged
    for override in [_read_toml(Path(path)) for path in paths] + ([overrides] if overrides else []):
        _check_known(override, schema, "")
        merged = _merge(merged, override)
    return parse_config(merged, tuple(str(p) for p in paths))


def parse_config(data: dict[str, Any], source_paths: tuple[str, ...] = ()) -> AppConfig:
    """Validate an already merged configuration mapping."""
    root = _Reader(data, "")
    scenario = _parse_scenario(root)
    planner_table = root.table("planner")
    fleet = _parse_fleet(root)
    return AppConfig(
        scenario=scenario,
        fleet=fleet,
        planner=_parse_planner(planner_table, scenario.uav_team.camera_fov_deg),
        planner_seed=planner_table.integer("seed"),
        evaluation=_parse_evaluation(root.table("evaluation"), scenario),
        source_paths=source_paths,
        service=_parse_service(root.table("service")),
        zenoh=_parse_zenoh(root.table("zenoh")),
        client=_parse_client(root.table("client")),
        mission=_parse_mission(root.table("mission"), scenario.uav_team.alt_max_agl_m),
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

    def strings(self, name: str) -> tuple[str, ...]:
        value = self.raw(name)
        if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
            raise ConfigError(self.key(name), f"must be a list of non-empty strings, got {value!r}")
        return tuple(value)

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


def _parse_planner(p: _Reader, camera_fov_deg: float) -> PlannerParams:
    s, t = p.table("sensor"), p.table("tiling")
    with s.building():
        sensor = SensorParams(
            ground_lengthscale_m=s.number("ground_lengthscale_m", "m", _positive, "> 0"),
            footprint_floor_m=s.number("footprint_floor_m", "m", _positive, "> 0"),
            kappa=s.number("kappa", "(dimensionless)", _positive, "> 0"),
            camera_fov_deg=camera_fov_deg,
            noise_floor=s.number("noise_floor", "(variance)", _positive, "> 0"),
            noise_gain=s.number("noise_gain", "(variance)", _non_negative, ">= 0"),
            noise_rate_per_m=s.number("noise_rate_per_m", "1/m", _non_negative, ">= 0"),
            sample_spacing_m=s.number("sample_spacing_m", "m", _positive, "> 0"),
            searcher_footprint_m=s.number("searcher_footprint_m", "m", _positive, "> 0"),
            searcher_noise=s.number("searcher_noise", "(variance)", _positive, "> 0"),
        )
    with t.building():
        tiling = TilingParams(
            single_tile_max_cells=t.integer("single_tile_max_cells", 1),
            tile_cells=t.integer("tile_cells", 16),
            halo_m=t.number("halo_m", "m", _positive, "> 0"),
        )
    with p.building():
        return PlannerParams(
            sensor=sensor,
            risk=RiskParams(
                kind=p.text("risk", ("weighted", "paper")), mass_fraction=p.number("risk_mass_fraction", "")
            ),
            tiling=tiling,
            adam=AdamParams(
                max_iterations=p.integer("max_iterations"),
                time_budget_s=p.number("time_budget_s", "s", _positive, "> 0"),
                lr_xy_m=p.number("learning_rate_xy_m", "m", _positive, "> 0"),
                lr_alt=p.number("learning_rate_alt", "(logit)", _positive, "> 0"),
                patience=p.integer("patience", 1),
            ),
            seeding=SeedParams(),
            seed_altitudes_m=p.numbers("seed_altitudes_m", "m"),
            nfz_margin_m=p.number("nfz_margin_m", "m", _non_negative, ">= 0"),
            segment_length_m=p.number("segment_length_m", "m", _positive, "> 0"),
            uav_sample_spacing_m=p.number("uav_sample_spacing_m", "m", _positive, "> 0"),
            alpha_length=p.number("alpha_length", "", _non_negative, ">= 0"),
            alpha_nfz=p.number("alpha_nfz", "", _non_negative, ">= 0"),
            alpha_smooth=p.number("alpha_smooth", "", _non_negative, ">= 0"),
            alpha_turn=p.number("alpha_turn", "", _non_negative, ">= 0"),
            min_turn_radius_m=p.number("min_turn_radius_m", "m", _non_negative, ">= 0"),
            length_target_fraction=p.number("length_target_fraction", "", lambda x: 0 < x <= 1, "in (0, 1]"),
            time_aware_heatmap=p.flag("time_aware_heatmap"),
            lawnmower_alt_agl_m=p.number("lawnmower_alt_agl_m", "m", _positive, "> 0"),
            manual_alt_agl_m=p.number("manual_alt_agl_m", "m", _positive, "> 0"),
        )


def _parse_evaluation(e: _Reader, scenario: ScenarioConfig) -> EvaluationConfig:
    model = e.text("lost_person_model", ("agent", "ring", "dynamic"))
    if model == scenario.lost_person.model:
        raise ConfigError(
            e.key("lost_person_model"),
            f"must differ from lost_person.model ({model!r}): plans are judged on people they were not planned for",
        )
    if model == "ring" and scenario.lost_person.ring is None:
        raise ConfigError(e.key("lost_person_model"), "'ring' needs lost_person.ring.distance_quantiles_km")
    a = e.table("agent")
    with e.building():
        detection = DetectionParams(
            camera_fov_deg=scenario.uav_team.camera_fov_deg,
            uav_p_max=e.number("uav_p_max", "(probability)"),
            uav_half_alt_m=e.number("uav_half_alt_m", "m", _positive, "> 0"),
            searcher_radius_m=e.number("searcher_radius_m", "m", _positive, "> 0"),
            searcher_p=e.number("searcher_p", "(probability)"),
            time_step_s=e.number("time_step_s", "s", _positive, "> 0"),
        )
    with a.building():
        agent = AgentParams(
            weights=a.numbers("weights", "(probability)"),
            step_m=a.number("step_m", "m", _positive, "> 0"),
            step_s=a.number("step_s", "s", _positive, "> 0"),
            hold_steps=a.integer("hold_steps", 1),
            mobile_time_scale_s=a.number("mobile_time_scale_s", "s", _positive, "> 0"),
            mobile_time_shape=a.number("mobile_time_shape", "(dimensionless)", _positive, "> 0"),
        )
    return EvaluationConfig(model, e.integer("people", 1), e.integer("seed"), detection, agent)


# --- The command-post daemon (``sar-gcs serve``), its Zenoh session and the client commands -------------------

ZENOH_MODES = ("router", "peer", "client")
# One Zenoh key chunk, no wildcards or verbatim chunks; also what may appear in a file name.
_ID_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.:-]{0,63}$")
RESERVED_INCIDENT_IDS = ("daemon",)


def check_identifier(value: str, key: str) -> str:
    """``value`` if it is a valid id (one key chunk: letters, digits, ``_ . : -``; 1-64 chars), else raise."""
    if not _ID_RE.match(value):
        raise ConfigError(
            key,
            f"must be 1-64 letters, digits, '_', '.', ':' or '-' (not starting with one of "
            f"the last four), got {value!r}",
        )
    return value


@dataclass(frozen=True, slots=True)
class ZenohConfig:
    """How a ``sar-gcs`` process opens its Zenoh session (the daemon; see :class:`ClientConfig` for clients).

    config_file: optional Zenoh JSON5 file loaded first (authentication, access control, TLS, tuning);
        ``mode``, ``listen``, ``connect`` and the scouting switches are then applied over it.
    """

    mode: str
    listen: tuple[str, ...]
    connect: tuple[str, ...]
    multicast_scouting: bool
    gossip_scouting: bool
    config_file: str


@dataclass(frozen=True, slots=True)
class ClientConfig:
    """Defaults of ``sar-gcs request`` and ``sar-gcs put`` (Zenoh client sessions)."""

    connect: tuple[str, ...]
    config_file: str
    incident: str
    timeout_s: float
    ack_timeout_s: float


@dataclass(frozen=True, slots=True)
class AreaConfig:
    """How the daemon derives an incident's planning area (see ``docs/api.md``)."""

    margin_m: float
    max_fill_fraction: float


@dataclass(frozen=True, slots=True)
class LimitsConfig:
    """Bounds on what a request may make the daemon do."""

    max_payload_bytes: int
    max_dem_pixels: int
    max_grid_cells: int
    max_time_limit_s: float
    max_items_per_kind: int
    ingest_queue_depth: int
    plan_queue_depth: int


@dataclass(frozen=True, slots=True)
class SubjectCategory:
    """Ring-model statistics for one lost-person subject category (``lkp`` property ``subject_category``)."""

    category: str
    distance_quantiles_km: tuple[float, ...]
    mobile_time_scale_s: float
    mobile_time_shape: float


@dataclass(frozen=True, slots=True)
class ServiceConfig:
    """The command-post daemon: identity, owned incidents, persistence, planning and upload switches."""

    daemon_id: str
    incidents: tuple[str, ...]
    data_dir: str
    auto_plan: bool
    auto_plan_debounce_s: float
    auto_upload: bool
    plan_queue_policy: str
    max_parallel_plans: int
    prepare_debounce_s: float
    progress_interval_s: float
    upload_timeout_s: float
    shutdown_timeout_s: float
    endurance_reserve_fraction: float
    area: AreaConfig
    limits: LimitsConfig
    subject_categories: tuple[SubjectCategory, ...]


def _parse_zenoh(z: _Reader) -> ZenohConfig:
    return ZenohConfig(
        mode=z.text("mode", ZENOH_MODES),
        listen=z.strings("listen"),
        connect=z.strings("connect"),
        multicast_scouting=z.flag("multicast_scouting"),
        gossip_scouting=z.flag("gossip_scouting"),
        config_file=z.text("config_file"),
    )


def _parse_client(c: _Reader) -> ClientConfig:
    return ClientConfig(
        connect=c.strings("connect"),
        config_file=c.text("config_file"),
        incident=check_identifier(c.text("incident"), c.key("incident")),
        timeout_s=c.number("timeout_s", "s", _positive, "> 0"),
        ack_timeout_s=c.number("ack_timeout_s", "s", _positive, "> 0"),
    )


def _parse_service(s: _Reader) -> ServiceConfig:
    incidents = s.strings("incidents")
    for i, incident in enumerate(incidents):
        check_identifier(incident, f"{s.key('incidents')}[{i}]")
        if incident in RESERVED_INCIDENT_IDS:
            raise ConfigError(f"{s.key('incidents')}[{i}]", f"{incident!r} is reserved (key sar/daemon/...)")
    if len(set(incidents)) != len(incidents):
        raise ConfigError(s.key("incidents"), f"must be unique, got {list(incidents)}")
    data_dir = s.text("data_dir")
    if not data_dir:
        raise ConfigError(s.key("data_dir"), "must name a directory")
    return ServiceConfig(
        daemon_id=check_identifier(s.text("daemon_id"), s.key("daemon_id")),
        incidents=incidents,
        data_dir=data_dir,
        auto_plan=s.flag("auto_plan"),
        auto_plan_debounce_s=s.number("auto_plan_debounce_s", "s", _non_negative, ">= 0"),
        auto_upload=s.flag("auto_upload"),
        plan_queue_policy=s.text("plan_queue_policy", ("queue", "reject")),
        max_parallel_plans=s.integer("max_parallel_plans", 1),
        prepare_debounce_s=s.number("prepare_debounce_s", "s", _non_negative, ">= 0"),
        progress_interval_s=s.number("progress_interval_s", "s", _non_negative, ">= 0"),
        upload_timeout_s=s.number("upload_timeout_s", "s", _positive, "> 0"),
        shutdown_timeout_s=s.number("shutdown_timeout_s", "s", _positive, "> 0"),
        endurance_reserve_fraction=s.number(
            "endurance_reserve_fraction", "(fraction)", lambda x: 0 <= x < 1, "in [0, 1)"
        ),
        area=_parse_area(s.table("area")),
        limits=_parse_limits(s.table("limits")),
        subject_categories=_parse_categories(s),
    )


def _parse_area(a: _Reader) -> AreaConfig:
    return AreaConfig(
        margin_m=a.number("margin_m", "m", _non_negative, ">= 0"),
        max_fill_fraction=a.number("max_fill_fraction", "(fraction)", lambda x: 0 <= x < 1, "in [0, 1)"),
    )


def _parse_limits(lim: _Reader) -> LimitsConfig:
    return LimitsConfig(
        max_payload_bytes=lim.integer("max_payload_bytes", 1024),
        max_dem_pixels=lim.integer("max_dem_pixels", 4),
        max_grid_cells=lim.integer("max_grid_cells", 4),
        max_time_limit_s=lim.number("max_time_limit_s", "s", _positive, "> 0"),
        max_items_per_kind=lim.integer("max_items_per_kind", 1),
        ingest_queue_depth=lim.integer("ingest_queue_depth", 1),
        plan_queue_depth=lim.integer("plan_queue_depth", 0),
    )


_CATEGORY_FIELDS = {"category", "distance_quantiles_km", "mobile_time_scale_s", "mobile_time_shape"}


def _parse_categories(s: _Reader) -> tuple[SubjectCategory, ...]:
    out = []
    for c in s.tables("subject_categories", _CATEGORY_FIELDS):
        quantiles = c.numbers("distance_quantiles_km", "km", 4)
        if not all(0 < a < b for a, b in zip(quantiles, quantiles[1:], strict=False)) or quantiles[0] <= 0:
            raise ConfigError(c.key("distance_quantiles_km"), f"must be increasing positive km, got {list(quantiles)}")
        out.append(
            SubjectCategory(
                category=c.text("category"),
                distance_quantiles_km=quantiles,
                mobile_time_scale_s=c.number("mobile_time_scale_s", "s", _positive, "> 0"),
                mobile_time_shape=c.number("mobile_time_shape", "(dimensionless)", _positive, "> 0"),
            )
        )
    names = [c.category for c in out]
    if len(names) != len(set(names)):
        raise ConfigError(s.key("subject_categories"), f"category values must be unique, got {names}")
    return tuple(out)


def _parse_mission(m: _Reader, alt_max_agl_m: float) -> MissionParams:
    """``[mission]``: path -> mission conversion; the height ceiling is ``uav.alt_max_agl_m``."""
    rally = m.raw("rally_points_lat_lon_deg")
    ok = isinstance(rally, list) and all(
        isinstance(p, list) and len(p) == 2 and all(isinstance(c, int | float) and not isinstance(c, bool) for c in p)
        for p in rally
    )
    if not ok:
        raise ConfigError(
            m.key("rally_points_lat_lon_deg"), f"must be a list of [lat, lon] pairs in deg, got {rally!r}"
        )
    return MissionParams(
        lateral_tolerance_m=m.number("lateral_tolerance_m", "m", _positive, "> 0"),
        vertical_tolerance_m=m.number("vertical_tolerance_m", "m", _positive, "> 0"),
        min_clearance_m=m.number("min_clearance_m", "m", _positive, "> 0"),
        max_alt_agl_m=alt_max_agl_m,
        alt_frame=m.text("alt_frame", ("amsl", "rel_home", "terrain")),
        vehicle_vertical_datum=m.text("vehicle_vertical_datum", ("as_dem", "EGM96", "EGM2008")),
        geoid_grid_dir=m.text("geoid_grid_dir"),
        takeoff_alt_agl_m=m.number("takeoff_alt_agl_m", "m", _non_negative, ">= 0"),
        end_action=m.text("end_action", ("rtl", "land")),
        rtl_alt_rel_home_m=m.number("rtl_alt_rel_home_m", "m", _non_negative, ">= 0"),
        camera_trigger_distance_m=m.number("camera_trigger_distance_m", "m", _non_negative, ">= 0"),
        acceptance_radius_m=m.number("acceptance_radius_m", "m", _non_negative, ">= 0"),
        fence=m.flag("fence"),
        fence_margin_m=m.number("fence_margin_m", "m", _non_negative, ">= 0"),
        rally_points_lat_lon_deg=tuple((float(p[0]), float(p[1])) for p in rally),
        rally_alt_agl_m=m.number("rally_alt_agl_m", "m", _positive, "> 0"),
    )
