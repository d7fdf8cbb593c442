"""``sar-gcs upload``: convert a plan for the vehicles of the config's ``[[fleet]]`` and upload it to them.

Conversion, checks and result printing live here; the transfer is the fleet uplink's, run from this
synchronous command through ``gcs.uplink.thread.FleetThread`` with the config's ``[uplink]`` options.
"""

from __future__ import annotations

import argparse
import logging
from collections.abc import Callable, Mapping, Sequence

from gcs.commands.mission import add_plan_arguments, convert_for, summary_table
from gcs.config.fleet import VehicleConfig
from gcs.config.load import load_config
from gcs.config.uplink import UploadOptions
from gcs.errors import ConfigError
from gcs.mission.items import VehicleMission
from gcs.uplink.results import VehicleResult
from gcs.uplink.thread import FleetThread

logger = logging.getLogger(__name__)

Uploader = Callable[[Sequence[VehicleConfig], Mapping[str, VehicleMission]], Mapping[str, VehicleResult]]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("upload", help="convert plan.geojson for the configured fleet and upload the missions")
    add_plan_arguments(p)
    p.add_argument("--dry-run", action="store_true", help="convert and check only; upload nothing")
    p.set_defaults(run=run)


def fleet_uploader(options: UploadOptions) -> Uploader:
    """Open the fleet (waiting up to ``discovery_timeout_s`` for its vehicles), upload, close."""

    def upload(vehicles: Sequence[VehicleConfig], missions: Mapping[str, VehicleMission]) -> dict[str, VehicleResult]:
        with FleetThread(vehicles, options) as fleet:
            return fleet.call(lambda f: f.upload(missions))

    return upload


def results_table(vehicles: Sequence[VehicleConfig], results: Mapping[str, VehicleResult]) -> str:
    lines = []
    for v in vehicles:
        result = results.get(v.uav_id)
        state = "no result" if result is None else ("ok" if result.ok else "FAILED")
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
    results = (uploader or fleet_uploader(config.uplink))(config.fleet, by_id)
    print(results_table(config.fleet, results))
    return 0 if all(u in results and results[u].ok for u in fleet_ids) else 1
