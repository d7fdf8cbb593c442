"""The one configuration loader: TOML files -> typed, validated dataclasses.

``config/default.toml`` is the schema (every key with its default). A scenario or user file overrides any
subset: tables merge key by key, arrays (including arrays of tables such as ``[[sectors]]``) replace the
default as a whole. Unknown keys are errors, because a mistyped safety limit must not silently fall back
to its default. Every error names the dotted key, the value received and the unit expected.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from gcs.config.evaluation import EvaluationConfig, parse_evaluation
from gcs.config.exercise import ExerciseConfig, parse_exercise
from gcs.config.fleet import VehicleConfig, VehicleDefaults, parse_fleet, parse_fleet_defaults
from gcs.config.http import HttpConfig, parse_http
from gcs.config.mission import MissionParams, parse_mission
from gcs.config.network import ClientConfig, ZenohConfig, parse_client, parse_zenoh
from gcs.config.planner import METHODS, parse_planner
from gcs.config.reader import TableReader
from gcs.config.scenario import ScenarioConfig, parse_scenario
from gcs.config.service import ServiceConfig, parse_service
from gcs.config.uplink import UploadOptions, parse_uplink
from gcs.errors import ConfigError
from planner.params import PlannerParams

CONFIG_DIR = Path(__file__).resolve().parents[2] / "config"


DEFAULT_CONFIG = CONFIG_DIR / "default.toml"


SCENARIO_DIR = CONFIG_DIR / "scenarios"


DEFAULT_SCENARIO = SCENARIO_DIR / "paper.toml"


T = TypeVar("T")


@dataclass(frozen=True, slots=True)
class AppConfig:
    """The whole configuration."""

    scenario: ScenarioConfig
    fleet: tuple[VehicleConfig, ...]
    planner: PlannerParams
    planner_seed: int
    planner_method: str  # [planner] method: what a plan request that names no method plans with
    evaluation: EvaluationConfig
    exercise: ExerciseConfig
    source_paths: tuple[str, ...]
    service: ServiceConfig
    zenoh: ZenohConfig
    client: ClientConfig
    fleet_defaults: VehicleDefaults
    mission: MissionParams
    uplink: UploadOptions
    # the [mock_fleet] table as merged (keys checked against default.toml); the mocks parse it (sitl_mocks.config)
    mock_fleet: Mapping[str, Any]
    http: HttpConfig  # the live map beside the daemon (docs/web.md)


def load_config(*paths: Path | str, overrides: dict[str, Any] | None = None) -> AppConfig:
    """Load ``default.toml`` and merge ``paths`` over it in order, then ``overrides`` (a nested mapping, e.g.
    from command-line flags); validate everything."""
    merged = _read_toml(DEFAULT_CONFIG)
    schema = merged
    for override in [_read_config_file(Path(path)) for path in paths] + ([overrides] if overrides else []):
        _check_known(override, schema, "")
        merged = _merge(merged, override)
    return parse_config(merged, tuple(str(p) for p in paths))


def parse_config(data: dict[str, Any], source_paths: tuple[str, ...] = ()) -> AppConfig:
    """Validate an already merged configuration mapping."""
    root = TableReader(data, "")
    scenario = parse_scenario(root)
    planner_table = root.table("planner")
    fleet_defaults = parse_fleet_defaults(root.table("fleet_defaults"), scenario.uav_defaults.limits)
    fleet = parse_fleet(root, fleet_defaults)
    evaluation = parse_evaluation(root.table("evaluation"), scenario)
    return AppConfig(
        scenario=scenario,
        fleet=fleet,
        planner=parse_planner(planner_table, scenario.uav_team.camera_fov_deg),
        planner_seed=planner_table.integer("seed"),
        planner_method=planner_table.text("method", METHODS),
        evaluation=evaluation,
        exercise=parse_exercise(root.table("exercise"), evaluation),
        source_paths=source_paths,
        service=parse_service(root.table("service")),
        zenoh=parse_zenoh(root.table("zenoh")),
        client=parse_client(root.table("client")),
        fleet_defaults=fleet_defaults,
        mission=parse_mission(root.table("mission"), scenario.uav_team.alt_max_agl_m),
        uplink=parse_uplink(root.table("uplink")),
        mock_fleet=root.table("mock_fleet").data,
        http=parse_http(root.table("http")),
    )


def _read_config_file(path: Path) -> dict[str, Any]:
    """A scenario or user file, with the file paths it names made relative to its own directory."""
    data = _read_toml(path)
    _anchor_file_paths(data, path.resolve().parent)
    return data


def _anchor_file_paths(data: dict[str, Any], base_dir: Path) -> None:
    """``terrain.geotiff_path`` is relative to the TOML file that sets it, so a scenario and its DEM travel
    together and plan from any working directory; absolute paths and ``""`` stay as they are."""
    terrain = data.get("terrain")
    if not isinstance(terrain, dict):
        return
    path = terrain.get("geotiff_path")
    if isinstance(path, str) and path and not Path(path).is_absolute():
        terrain["geotiff_path"] = str(base_dir / path)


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
