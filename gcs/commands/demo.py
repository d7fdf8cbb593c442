"""``sar-gcs demo``: the command post end to end on the embedded scenario, with mock aircraft; into ``out/demo/``.

The daemon (Zenoh on loopback), one PX4 and two ArduPilot mock vehicles, and a client that puts the
scenario's DEM tile and sector assignments, plans, uploads and checks that the vehicles hold the plan; then
the plan, pictures and ``.plan`` files are written and the plan's benchmark row printed (:mod:`gcs.demo`).
"""

from __future__ import annotations

import argparse
import math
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


def demo_table(scenario: str, risk_kind: str, people_model: str, row: dict[str, float]) -> str:
    """The demo plan's numbers (its ``bench paper`` row) as a two-line table."""
    other = "paper" if risk_kind == "weighted" else "weighted"
    cols = [
        (f"{risk_kind} risk %", row["risk_pct_of_no_uav"], ".1f"),
        (f"{other} risk %", row.get(f"{other}_risk_pct_of_no_uav", math.nan), ".1f"),
        ("POS", row["pos"], ".3f"),
        ("found %", row["found_pct"], ".1f"),
        ("by UAV %", row["found_by_uav_pct"], ".1f"),
        ("mean t find s", row["mean_time_to_find_s"], ".0f"),
        ("flight m", row["flight_length_m"], ".0f"),
    ]
    head = "  ".join(f"{name:>13}" for name, _, _ in cols)
    values = "  ".join(f"{v:>13{fmt}}" if math.isfinite(v) else f"{'n/a':>13}" for _, v, fmt in cols)
    title = f"{scenario}: the demo plan; found % of people from the {people_model} model (one draw)"
    return "\n".join([title, head, values])


def run(args: argparse.Namespace) -> int:
    from gcs.config.load import load_config
    from gcs.demo import run_demo

    t0 = time.perf_counter()

    def say(text: str) -> None:
        print(f"[{time.perf_counter() - t0:6.1f} s] {text}", flush=True)

    result = run_demo((args.scenario, *args.config), args.out, args.time_limit_s, say)
    app = load_config(args.scenario, *args.config)
    print(demo_table(app.scenario.name, app.planner.risk.kind, app.evaluation.lost_person_model, result.row))
    pictures = ("plan.png", "plan3d.png", "terrain_searchers.png", "heatmap.png", "world.json")
    written = ", ".join([*(p.name for p in result.files), *pictures])
    print(f"wrote {written} to {args.out}; daemon state in {args.out / 'daemon'}")
    print(f"demo done in {time.perf_counter() - t0:.1f} s; daemon, mock fleet and client shut down", file=sys.stderr)
    return 0
