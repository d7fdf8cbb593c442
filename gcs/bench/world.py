"""``sar-gcs bench world``: lost-person Monte Carlo and searcher simulation speed on the paper's setup.

JSON keys (a contract): ``lost_person_walkers``, ``lost_person_time_s``, ``searchers_time_s``, plus
``searchers``, ``sectors``, ``steps`` and ``repeats`` for context. Times are the median of ``--repeats``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np

from gcs.config.load import DEFAULT_SCENARIO, load_config
from gcs.planning.world import build_scenario, make_lost_person_model
from planner.lost_person import snapshot_times_s
from planner.searcher import simulate_searchers


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("world", help="time 25,000 dynamic walkers and the searchers on the paper's area")
    p.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO)
    p.add_argument("--json", type=Path, default=None, help="also write the figures as JSON here")
    p.add_argument("--repeats", type=int, default=3)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    cfg = load_config(args.scenario).scenario
    scenario = build_scenario(cfg)
    model = make_lost_person_model(cfg.lost_person)
    times_s = snapshot_times_s(scenario.timing.search_end_s, cfg.lost_person.snapshot_interval_s)
    walkers = cfg.lost_person.walkers
    lp_times, s_times = [], []
    n_searchers = 0
    for r in range(args.repeats):
        t0 = time.perf_counter()
        model.simulate(scenario.terrain, scenario.lkp_enu_m, walkers, times_s, np.random.default_rng(r))
        t1 = time.perf_counter()
        tracks = simulate_searchers(scenario.terrain, scenario.sectors, cfg.searchers)
        t2 = time.perf_counter()
        lp_times.append(t1 - t0)
        s_times.append(t2 - t1)
        n_searchers = len(tracks)
    result = {
        "lost_person_model": model.name,
        "lost_person_walkers": walkers,
        "lost_person_time_s": statistics.median(lp_times),
        "lost_person_simulated_s": float(times_s[-1]),
        "searchers": n_searchers,
        "sectors": len(scenario.sectors),
        "searchers_time_s": statistics.median(s_times),
        "repeats": args.repeats,
    }
    print(
        f"lost person ({model.name}): {walkers} walkers over {times_s[-1]:.0f} s simulated in "
        f"{result['lost_person_time_s']:.3f} s (target <= 2 s)\n"
        f"searchers: {n_searchers} in {len(scenario.sectors)} sectors simulated in "
        f"{result['searchers_time_s']:.3f} s (target <= 1 s)\n"
        f"median of {args.repeats} runs"
    )
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0
