"""``sar-gcs bench scale``: planning time and peak memory on growing areas.

Each run plans a synthetic incident of the given side (10 m cells) in its own process, so its peak
resident memory is its own: ring-model lost person around the centre, three sector strips with two
searchers each, two no-fly zones, and a team whose flight length would cover a quarter of the area as a
60 m lawnmower. The optimiser runs a fixed number of iterations (no time limit), so the times measure
the work, and the growth exponent is the slope of log(time) against log(cells). ``--method`` (default
``[planner] method``, ``pos``) picks the planner; each run row says which (``method``).

JSON (a contract): ``{"runs": [{"side_m", "cells", "uavs", "time_s", "peak_rss_mb", ...}], "growth_exponent"}``.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from gcs.bench.report import write_json
from gcs.config.load import DEFAULT_CONFIG, parse_config
from gcs.outputs.plan_geojson import plan_document
from gcs.planning.run import plan_scenario
from gcs.planning.types import PlanRequest
from gcs.planning.world import planning_inputs

RUNS = ((400, 3), (1000, 4), (2000, 6), (4000, 8), (5000, 8))
ITERATIONS = 100


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("scale", help="planning time and memory on 400 m .. 5 km squares")
    p.add_argument("--json", type=Path, default=None)
    p.add_argument("--iterations", type=int, default=ITERATIONS, help="optimiser iterations per run")
    p.add_argument("--max-side", type=float, default=5000.0, help="largest side to try (m)")
    p.add_argument("--method", choices=("pos", "risk"), default=None, help="planner (default [planner] method)")
    p.add_argument("--one", nargs=2, type=float, metavar=("SIDE_M", "UAVS"), help=argparse.SUPPRESS)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    if args.one is not None:
        print(json.dumps(run_one(args.one[0], int(args.one[1]), args.iterations, args.method)))
        return 0
    runs = []
    for side, uavs in RUNS:
        if side > args.max_side:
            continue
        cmd = [
            sys.executable,
            "-m",
            "gcs",
            "bench",
            "scale",
            "--one",
            str(side),
            str(uavs),
            "--iterations",
            str(args.iterations),
            *(["--method", args.method] if args.method else []),
        ]
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
        if done.returncode != 0:
            print(f"{side:.0f} m with {uavs} UAVs failed: {done.stderr.strip().splitlines()[-1:]}")
            continue
        row = json.loads(done.stdout.strip().splitlines()[-1])
        runs.append(row)
        print(
            f"{row['side_m']:>6.0f} m  {row['cells']:>7d} cells  {row['uavs']} UAVs  {row['time_s']:7.1f} s "
            f"(optimiser {row['optimiser_time_s']:.1f} s, {row['iterations']} iterations)  "
            f"{row['peak_rss_mb']:7.0f} MB",
            flush=True,
        )
    cells = np.array([r["cells"] for r in runs], dtype=float)
    times = np.array([r["time_s"] for r in runs], dtype=float)
    exponent = float(np.polyfit(np.log(cells), np.log(times), 1)[0]) if len(runs) >= 2 else float("nan")
    print(f"growth exponent of time against cells: {exponent:.2f}")
    if args.json is not None:
        write_json(args.json, {"runs": runs, "growth_exponent": exponent})
    return 0


def scenario_dict(side_m: float, n_uavs: int) -> dict[str, Any]:
    """A synthetic incident of ``side_m`` metres, in the configuration schema."""
    c = side_m / 2.0
    strip = side_m / 3.0
    budget = 0.25 * side_m * side_m / (2 * 60.0 * np.tan(np.radians(30.0))) / n_uavs
    sectors = []
    for k, name in enumerate("ABC"):
        x0, x1 = k * strip, (k + 1) * strip
        sectors.append({
            "sector_id": name, "polygon_enu_m": [[x0, 0.0], [x1, 0.0], [x1, side_m], [x0, side_m]],
            "entry_enu_m": [x0 + 0.5 * strip, 0.02 * side_m], "exit_enu_m": [x0 + 0.5 * strip, 0.98 * side_m],
            "searcher_count": 2, "searcher_speed_m_s": 1.4,
        })  # fmt: skip
    uavs = []
    for i in range(n_uavs):
        x = (i + 0.5) / n_uavs * side_m
        uavs.append({"uav_id": f"uav{i + 1}", "start_enu_m": [x, 0.015 * side_m], "end_enu_m": [x, 0.985 * side_m],
                     "path_length_budget_m": max(budget, 1.2 * side_m)})  # fmt: skip
    base = _defaults()
    return {
        **base,
        "scenario": {**base["scenario"], "name": f"scale-{side_m:.0f}", "search_start_s": 3600.0},
        "area": {"size_x_m": side_m, "size_y_m": side_m, "resolution_m": 10.0},
        "lost_person": {**base["lost_person"], "model": "ring", "lkp_enu_m": [c, c],
                        "ring": {**base["lost_person"]["ring"],
                                 "distance_quantiles_km": [side_m * f / 1000.0 for f in (0.15, 0.35, 0.65, 1.5)]}},
        "sectors": sectors,
        "no_fly_zones": [
            {"zone_id": "z1", "centre_enu_m": [0.3 * side_m, 0.65 * side_m], "radius_m": 0.04 * side_m},
            {"zone_id": "z2", "centre_enu_m": [0.7 * side_m, 0.33 * side_m], "radius_m": 0.035 * side_m},
        ],
        "uav": {**base["uav"], "vehicles": uavs},
    }  # fmt: skip


def _defaults() -> dict[str, Any]:
    """``config/default.toml`` as a plain mapping, the base the synthetic incidents override."""
    with DEFAULT_CONFIG.open("rb") as f:
        return tomllib.load(f)


def run_one(side_m: float, n_uavs: int, iterations: int, method: str | None = None) -> dict[str, Any]:
    config = parse_config(scenario_dict(side_m, n_uavs))
    method = config.planner_method if method is None else method
    from dataclasses import replace

    planner = replace(config.planner, adam=replace(config.planner.adam, max_iterations=iterations, time_budget_s=1e6))
    t0 = time.perf_counter()
    inputs = planning_inputs(config.scenario)
    outcome = plan_scenario(inputs, PlanRequest(seed=0, method=method), planner)
    plan_document(outcome)  # a plan request's time includes its document, as the CLI and the daemon build it
    elapsed = time.perf_counter() - t0
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return {
        "side_m": side_m,
        "method": method,
        "cells": config.scenario.grid.n_cells,
        "uavs": n_uavs,
        "time_s": elapsed,
        "peak_rss_mb": peak_mb,
        "iterations": outcome.result.iterations,
        "optimiser_time_s": outcome.result.planning_time_s,
        "risk_pct_of_no_uav": outcome.risk_pct_of_no_uav,
    }
