"""``sar-gcs mission``: convert a plan into per-vehicle QGC ``.plan`` files, a KML and a summary (no upload)."""

from __future__ import annotations

import argparse
import json
import logging
import re
from collections.abc import Sequence
from pathlib import Path

from gcs.config.fleet import AUTOPILOTS
from gcs.config.load import AppConfig, load_config
from gcs.errors import MissionError
from gcs.mission.convert import ConvertedMission
from gcs.mission.kml import plan_kml
from gcs.mission.plan import convert_plan, summary_document
from gcs.mission.qgc import qgc_plan_text, verify_plan
from gcs.mission.site import MissionSite, load_site
from gcs.mission.sortie import sortie_limits
from gcs.outputs.plan_geojson import PlanDocument

logger = logging.getLogger(__name__)

KML_FILE = "plan.kml"
SUMMARY_FILE = "mission_summary.json"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("mission", help="convert plan.geojson into QGC .plan files, KML and a summary (no upload)")
    add_plan_arguments(p)
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument(
        "--autopilot",
        default="px4",
        help=f"flavour for vehicles not in the config's [[fleet]] ({' or '.join(AUTOPILOTS)}; default px4)",
    )
    p.add_argument("--no-verify", action="store_true", help="skip re-importing each .plan through MAVSDK")
    p.set_defaults(run=run)


def add_plan_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--plan", type=Path, required=True, help="plan.geojson (terrain.tif must lie beside it)")
    p.add_argument("--config", type=Path, action="append", default=[], help="TOML merged over default.toml")


def plan_file_name(uav_id: str) -> str:
    """``<uav_id>.plan``, with characters other than letters, digits, ``.``, ``_`` and ``-`` as ``_``."""
    return re.sub(r"[^A-Za-z0-9._-]", "_", uav_id) + ".plan"


def summary_table(missions: Sequence[ConvertedMission]) -> str:
    """One line per vehicle: items, waypoints, length, items per km, clearance, lateral error, and the sortie's
    air time against the endurance less its reserve (``-``: no endurance configured)."""
    head = f"{'uav':<10} {'autopilot':<9} {'frame':<8} {'items':>5} {'wps':>4} {'km':>6} {'items/km':>8} "
    head += f"{'min clear m':>11} {'max lat m':>9} {'sortie s':>8} {'max s':>6}"
    lines = [head]
    for m in missions:
        r = m.report
        budget = "-" if r.endurance_s is None or r.reserve_s is None else f"{r.endurance_s - r.reserve_s:.0f}"
        lines.append(
            f"{r.uav_id:<10} {r.autopilot:<9} {r.alt_frame:<8} {r.mission_items:>5} {r.waypoints:>4} "
            f"{r.path_length_m / 1000:>6.2f} {r.items_per_km:>8.1f} {r.min_clearance_m:>11.1f} "
            f"{r.max_lateral_error_m:>9.2f} {r.sortie_time_s:>8.0f} {budget:>6}"
        )
    return "\n".join(lines)


def convert_for(
    args: argparse.Namespace, config: AppConfig, fleet_only: bool = False
) -> tuple[PlanDocument, MissionSite, list[ConvertedMission]]:
    """Load the plan and convert its paths (only the ``[[fleet]]`` vehicles' when ``fleet_only``).

    Flavour and speed come from ``[[fleet]]`` for the vehicles listed there, else ``--autopilot``; each
    sortie must fit its vehicle's endurance less its reserve in the configured wind
    (:func:`gcs.mission.sortie.sortie_limits`), or the conversion stops with a :class:`SortieError`.
    """
    doc, site = load_site(args.plan, config.mission)
    fleet = {v.uav_id: v for v in config.fleet}
    planned = [p.uav_id for p in doc.uav_paths]
    if fleet_only:
        for uav_id in fleet:
            if uav_id not in planned:
                raise MissionError(uav_id, f"the plan has no uav_path for this fleet vehicle (plan has {planned})")
    default = getattr(args, "autopilot", "px4")
    autopilots = {u: fleet[u].autopilot if u in fleet else default for u in planned}
    speeds = {u: v.speed_m_s for u, v in fleet.items()}
    only = list(fleet) if fleet_only else None
    sorties = sortie_limits(config.scenario, config.fleet, planned)
    return doc, site, convert_plan(doc, site, config.mission, autopilots, speeds, only, sorties)


def write_atomically(path: Path, text: str) -> None:
    """Write ``text`` to a temporary file beside ``path``, then rename it: readers never see half a file."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)


def run(args: argparse.Namespace) -> int:
    config = load_config(*args.config)
    doc, site, missions = convert_for(args, config)
    texts = {m.uav_id: qgc_plan_text(m) for m in missions}
    if not args.no_verify:
        for m in missions:
            verify_plan(m, texts[m.uav_id])
    kml = plan_kml(doc, missions, site)
    summary = summary_document(missions, args.plan, site)
    summary["verified_by_mavsdk_import"] = not args.no_verify
    args.out.mkdir(parents=True, exist_ok=True)  # only once every vehicle converted and verified
    for uav_id, text in texts.items():
        write_atomically(args.out / plan_file_name(uav_id), text)
    write_atomically(args.out / KML_FILE, kml)
    write_atomically(args.out / SUMMARY_FILE, json.dumps(summary, indent=2, allow_nan=False) + "\n")
    print(summary_table(missions))
    verified = "" if args.no_verify else ", each re-imported by MAVSDK to identical items"
    print(f"wrote {len(missions)} .plan files{verified}, {KML_FILE} and {SUMMARY_FILE} to {args.out}")
    return 0
