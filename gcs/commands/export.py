"""``sar-gcs export caltopo|gpx --plan DIR/plan.geojson --out FILE``: a plan for CalTopo/SARTopo or GPS units
(``docs/exports.md``)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from gcs.config.load import load_config
from gcs.errors import GcsError
from gcs.outputs.caltopo import caltopo_document
from gcs.outputs.gpx import plan_gpx, write_atomic
from gcs.outputs.plan_geojson import PlanDocument, read_plan


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export", help="write a plan as a CalTopo/SARTopo GeoJSON import or as GPX 1.1 routes")
    what = p.add_subparsers(dest="format", required=True, metavar="FORMAT")
    caltopo = what.add_parser("caltopo", help="GeoJSON of CalTopo Shapes: each UAV's route and swept area")
    gpx = what.add_parser("gpx", help="GPX 1.1, one <rte> per UAV with AMSL heights")
    for q in (caltopo, gpx):
        q.add_argument("--plan", type=Path, required=True, help="plan.geojson")
        q.add_argument("--out", type=Path, required=True, help="file to write (atomically)")
        q.add_argument("--config", type=Path, action="append", default=[], help="TOML merged over default.toml")
    p.set_defaults(run=run)


def _read(path: Path) -> PlanDocument:
    try:
        text = path.read_text()
    except OSError as err:
        raise GcsError(f"cannot read plan {path}: {err.strerror or err}") from None
    except UnicodeDecodeError:
        raise GcsError(f"plan {path} is not UTF-8 text") from None
    try:
        doc = json.loads(text)
    except ValueError as err:
        raise GcsError(f"plan {path} is not valid JSON: {err}") from None
    plan = read_plan(doc if isinstance(doc, dict) else {"type": None})
    if not plan.uav_paths:
        raise GcsError(f"plan {path} has no uav_path features")
    return plan


def camera_fov_deg(plan: PlanDocument, config: list[Path]) -> float:
    """The plan's ``properties.camera_fov_deg`` where it has one, else the config's ``[uav] camera_fov_deg``."""
    value = plan.properties.get("camera_fov_deg")
    if value is None:
        return float(load_config(*config).scenario.uav_team.camera_fov_deg)
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not (0 < value < 180)
        or not math.isfinite(value)
    ):
        raise GcsError(f"plan properties.camera_fov_deg must be a number in (0, 180) deg, got {value!r}")
    return float(value)


def run(args: argparse.Namespace) -> int:
    plan = _read(args.plan)
    if args.format == "caltopo":
        fov = camera_fov_deg(plan, args.config)
        data = (json.dumps(caltopo_document(plan, fov), allow_nan=False) + "\n").encode()
    else:
        data = plan_gpx(plan)
    try:
        write_atomic(args.out, data)
    except OSError as err:
        raise GcsError(f"cannot write {args.out}: {err.strerror or err}") from None
    print(f"{args.out}: {len(plan.uav_paths)} UAV route(s), {args.format}")
    return 0
