"""``sar-gcs upload``: convert a plan for the vehicles of the config's ``[[fleet]]`` and upload it to them.

Conversion, checks and result printing live here; the transfer itself is the fleet uploader's
(:data:`UPLOADER_MODULE`: ``upload_fleet(vehicles, missions, options)`` returning ``{uav_id: result}`` with
``result.ok``), imported only when an upload is made, with the config's ``[uplink]`` options when present.
"""

from __future__ import annotations

import argparse
import importlib
import logging
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from gcs.commands.mission import add_plan_arguments, convert_for, summary_table
from gcs.config.fleet import VehicleConfig
from gcs.config.load import AppConfig, load_config
from gcs.errors import ConfigError, GcsError
from gcs.mission.items import VehicleMission

logger = logging.getLogger(__name__)

UPLOADER_MODULE = "gcs.uplink.fleet"
Uploader = Callable[[Sequence[VehicleConfig], Mapping[str, VehicleMission]], Mapping[str, Any]]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("upload", help="convert plan.geojson for the configured fleet and upload the missions")
    add_plan_arguments(p)
    p.add_argument("--dry-run", action="store_true", help="convert and check only; upload nothing")
    p.set_defaults(run=run)


def fleet_uploader(config: AppConfig) -> Uploader:
    """The fleet uploader's ``upload_fleet`` bound to ``config``'s upload options; a clear error while the
    uploader is not installed."""
    try:
        module = importlib.import_module(UPLOADER_MODULE)
    except ModuleNotFoundError as err:
        if err.name is None or not UPLOADER_MODULE.startswith(err.name):
            raise  # the uploader is there but one of its own imports is missing
        raise GcsError(
            f"vehicle upload is not available: the fleet uploader ({UPLOADER_MODULE}.upload_fleet) is not installed; "
            "use --dry-run, or 'sar-gcs mission' to write .plan files for QGroundControl"
        ) from None
    options = getattr(config, "uplink", None)  # [uplink] timeouts and retries, parsed by the uploader's config

    def upload(vehicles: Sequence[VehicleConfig], missions: Mapping[str, VehicleMission]) -> Mapping[str, Any]:
        results: Mapping[str, Any] = module.upload_fleet(vehicles, missions, options)
        return results

    return upload


def succeeded(result: Any) -> bool:
    """Whether one vehicle's upload result reports success (``ok``/``success`` attribute, else truthiness)."""
    for name in ("ok", "success"):
        if hasattr(result, name):
            return bool(getattr(result, name))
    return bool(result)


def results_table(vehicles: Sequence[VehicleConfig], results: Mapping[str, Any]) -> str:
    lines = []
    for v in vehicles:
        result = results.get(v.uav_id)
        state = "no result" if result is None else ("ok" if succeeded(result) else "FAILED")
        text = "" if result is None else str(result).removeprefix(f"{v.uav_id}: ")
        detail = f"  {text}" if text else ""
        lines.append(f"{v.uav_id:<10} sysid {v.system_id:<3} {v.autopilot:<9} {state}{detail}")
    return "\n".join(lines)


def run(args: argparse.Namespace, uploader: Uploader | None = None) -> int:
    config = load_config(*args.config)
    if not config.fleet:
        raise ConfigError("fleet", "upload needs at least one [[fleet]] vehicle in the config")
    doc, _, missions = convert_for(args, config, fleet_only=True)
    fleet_ids = [v.uav_id for v in config.fleet]
    for p in doc.uav_paths:
        if p.uav_id not in fleet_ids:
            print(f"{p.uav_id}: in the plan but not in [[fleet]]; not uploaded")
    print(summary_table(missions))
    by_id = {m.uav_id: m.vehicle_mission for m in missions}
    if args.dry_run:
        print(f"dry run: {len(by_id)} missions converted and checked; nothing uploaded")
        return 0
    results = (uploader or fleet_uploader(config))(config.fleet, by_id)
    print(results_table(config.fleet, results))
    return 0 if all(u in results and succeeded(results[u]) for u in fleet_ids) else 1
