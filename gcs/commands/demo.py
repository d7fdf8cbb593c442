"""``sar-gcs demo``: the command post end to end on the embedded scenario, with mock aircraft; into ``out/demo/``.

The daemon (Zenoh on loopback), one PX4 and two ArduPilot mock vehicles, and a client that puts the
scenario's DEM tile and sector assignments, plans, uploads and checks that the vehicles hold the plan; then
the plan, pictures and ``.plan`` files are written and the plan's benchmark row printed (:mod:`gcs.demo`).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from gcs.config.load import DEFAULT_SCENARIO


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="daemon + mock fleet + client on the embedded scenario: plan, upload, verify")
    p.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO, help="scenario TOML (default paper.toml)")
    p.add_argument("--config", type=Path, action="append", default=[], help="extra TOML merged over it")
    p.add_argument("--out", type=Path, default=Path("out/demo"), help="output directory (default out/demo)")
    p.add_argument("--time-limit-s", type=float, default=None, help="planner budget (default planner.time_budget_s)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from gcs.bench.paper import format_table
    from gcs.config.load import load_config
    from gcs.demo import run_demo

    t0 = time.perf_counter()

    def say(text: str) -> None:
        print(f"[{time.perf_counter() - t0:6.1f} s] {text}", flush=True)

    result = run_demo((args.scenario, *args.config), args.out, args.time_limit_s, say)
    app = load_config(args.scenario, *args.config)
    table = {
        "scenario": app.scenario.name,
        "risk_kind": app.planner.risk.kind,
        "seeds": 1,
        "evaluation_model": app.evaluation.lost_person_model,
        "scenarios": [{"name": "risk", **result.row}],
    }
    print(format_table(table).replace("nan", "n/a"))
    pictures = ("plan.png", "plan3d.png", "terrain_searchers.png", "heatmap.png", "world.json")
    written = ", ".join([*(p.name for p in result.files), *pictures])
    print(f"wrote {written} to {args.out}; daemon state in {args.out / 'daemon'}")
    print(f"demo done in {time.perf_counter() - t0:.1f} s; daemon, mock fleet and client shut down", file=sys.stderr)
    return 0
