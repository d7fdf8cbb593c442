"""``sar-gcs request plan|upload|status|mission``: drive a running daemon from a shell (Zenoh client)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from gcs.config.load import load_config
from gcs.outputs.plan_geojson import write_plan
from gcs.service.client import Client


def add_client_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", type=Path, action="append", default=[], help="TOML with a [client] section")
    p.add_argument("--incident", default=None, help="incident id (default client.incident)")
    p.add_argument("--connect", action="append", default=None, help="Zenoh endpoint of the daemon (repeatable)")
    p.add_argument("--zenoh-config", default=None, help="Zenoh JSON5 file (credentials, TLS) for this client")
    p.add_argument("--timeout-s", type=float, default=None, help="reply timeout (default client.timeout_s)")


def open_client(args: argparse.Namespace) -> Client:
    cfg = load_config(*args.config).client
    client = Client.open(cfg, args.incident, args.connect, args.zenoh_config)
    if args.timeout_s is not None:
        client.timeout_s = args.timeout_s
    try:
        client.wait_for_daemon(min(client.timeout_s, 10.0))
    except BaseException:
        client.close()
        raise
    return client


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("request", help="query a running daemon: plan, upload, status, mission")
    what = p.add_subparsers(dest="request", required=True, metavar="REQUEST")
    status = what.add_parser("status", help="what the daemon holds for the incident (JSON)")
    add_client_arguments(status)
    status.set_defaults(run=run_status)
    plan = what.add_parser("plan", help="plan now; print the summary and optionally write plan.geojson")
    add_client_arguments(plan)
    plan.add_argument("--uavs", default=None, help="comma-separated vehicle ids (default: all registered)")
    plan.add_argument("--budget-m", type=float, default=None, help="path length budget per vehicle")
    plan.add_argument("--seed", type=int, default=None)
    plan.add_argument("--time-limit-s", type=float, default=None, help="planner time limit")
    plan.add_argument("--method", default=None)
    plan.add_argument("--out", type=Path, default=None, help="write the plan document here")
    plan.set_defaults(run=run_plan)
    upload = what.add_parser("upload", help="upload a stored plan to its vehicles")
    add_client_arguments(upload)
    upload.add_argument("--plan-id", default="latest")
    upload.add_argument("--uavs", default=None, help="comma-separated vehicle ids (default: all in the plan)")
    upload.set_defaults(run=run_upload)
    mission = what.add_parser("mission", help="the mission items of one vehicle for a stored plan (JSON)")
    add_client_arguments(mission)
    mission.add_argument("uav_id")
    mission.add_argument("--plan-id", default="latest")
    mission.set_defaults(run=run_mission)


def _print_json(doc: Any) -> None:
    json.dump(doc, sys.stdout, indent=2)
    sys.stdout.write("\n")


def run_status(args: argparse.Namespace) -> int:
    with open_client(args) as client:
        _print_json(client.status())
    return 0


def run_plan(args: argparse.Namespace) -> int:
    uav_ids = [u for u in args.uavs.split(",") if u] if args.uavs else None
    with open_client(args) as client:
        doc = client.plan(
            uav_ids=uav_ids, budget_m=args.budget_m, seed=args.seed, time_limit_s=args.time_limit_s, method=args.method
        )
    props = doc["properties"]
    uavs = [f["properties"]["uav_id"] for f in doc["features"] if f["properties"].get("kind") == "uav_path"]
    print(
        f"plan {props['plan_id']} for {props['incident']}: risk {props.get('risk_pct_of_no_uav', float('nan')):.1f} % "
        f"of the no-UAV risk, planner {props.get('planning_time_s', float('nan')):.1f} s, vehicles {uavs}"
    )
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        write_plan(args.out, doc)
        print(f"wrote {args.out}")
    return 0


def run_upload(args: argparse.Namespace) -> int:
    uav_ids = [u for u in args.uavs.split(",") if u] if args.uavs else None
    with open_client(args) as client:
        reply = client.upload(args.plan_id, uav_ids)
    for uav_id, result in sorted(reply["results"].items()):
        print(f"{uav_id}: {'ok' if result.get('ok') else 'FAILED'} {result.get('message', '')}".rstrip())
    print(f"plan {reply['plan_id']} uploaded to {len(reply['results'])} vehicle(s)")
    return 0


def run_mission(args: argparse.Namespace) -> int:
    with open_client(args) as client:
        _print_json(client.mission(args.uav_id, args.plan_id))
    return 0
