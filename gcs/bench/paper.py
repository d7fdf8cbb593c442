"""``sar-gcs bench paper``: the paper's Table I plus the lawnmower survey, with search effectiveness.

For each seed: simulate the world, plan the five scenarios (no UAVs, manual, RRT*, risk-optimised,
lawnmower at the risk plan's flight lengths), then judge each with the evaluator on people from a
lost-person model other than the one planned with. Figures are averaged over seeds.

JSON (a contract): ``{"scenarios": [{"name", "risk_pct_of_no_uav", "pos", "found_pct",
"mean_time_to_find_s", "planning_time_s", ...}, ...], "seeds": N}``; extra keys add context.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from gcs.config.load import DEFAULT_SCENARIO, AppConfig, load_config
from gcs.planning.evaluation import evaluate_plan, evaluation_people
from gcs.planning.run import plan_world, run_method
from gcs.planning.world import planning_inputs
from gcs.progress import ConsoleProgress
from planner.context import make_context
from planner.pipeline import paths_risk
from planner.plan import PlanResult

ORDER = ("no_uav", "manual", "rrt_star", "risk", "lawnmower")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("paper", help="the paper's benchmark table (+ lawnmower) with search effectiveness")
    p.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO)
    p.add_argument("--config", type=Path, action="append", default=[])
    p.add_argument("--json", type=Path, default=None)
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--out", type=Path, default=None, help="also draw POS-over-time pictures here")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    config = load_config(args.scenario, *args.config)
    progress = ConsoleProgress()
    rows: dict[str, list[dict[str, float]]] = {name: [] for name in ORDER}
    curves: dict[str, Any] = {}
    for seed in range(args.seeds):
        for name, row, curve in run_seed(config, seed, progress):
            rows[name].append(row)
            curves.setdefault(name, []).append(curve)
    progress.close()
    table = [{"name": name, **_mean(rows[name])} for name in ORDER]
    result = {
        "scenario": config.scenario.name,
        "risk_kind": config.planner.risk.kind,
        "evaluation_model": config.evaluation.lost_person_model,
        "scenarios": table,
        "seeds": args.seeds,
    }
    print(format_table(result))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    if args.out is not None:
        _pictures(curves, args.out)
    return 0


def run_seed(config: AppConfig, seed: int, progress: ConsoleProgress) -> list[tuple[str, dict[str, float], Any]]:
    """Plan and judge the five scenarios for one seed."""
    lp = replace(config.scenario.lost_person, seed=config.scenario.lost_person.seed + seed)
    config = replace(config, scenario=replace(config.scenario, lost_person=lp))
    inputs = planning_inputs(config.scenario)
    progress(f"seed {seed}: world", 0.0)
    world = plan_world(inputs)
    ctx = make_context(world, config.planner)
    other = "paper" if config.planner.risk.kind == "weighted" else "weighted"
    ctx_other = make_context(world, replace(config.planner, risk=replace(config.planner.risk, kind=other)))
    rng = np.random.default_rng(config.planner_seed + seed)
    plans: dict[str, PlanResult] = {}
    for name in ("risk", "no_uav", "manual", "rrt_star"):
        progress(f"seed {seed}: {name}", 0.0)
        plans[name] = run_method(ctx, name, rng)
    lengths = {p.uav_id: c.length_m for p, c in zip(plans["risk"].uav_paths, plans["risk"].checks, strict=True)}
    progress(f"seed {seed}: lawnmower", 0.0)
    plans["lawnmower"] = run_method(ctx, "lawnmower", rng, lengths_m=lengths)
    progress(f"seed {seed}: evaluation people", 0.0)
    setup = evaluation_people(config, world, config.evaluation.seed + seed)
    out = []
    for name in ORDER:
        progress(f"seed {seed}: evaluating {name}", 0.0)
        ev = evaluate_plan(config, world, plans[name], setup, config.evaluation.seed + 7919 * (seed + 1))
        cps = [p.control_points_m for p in plans[name].uav_paths]
        row = {
            "risk_pct_of_no_uav": plans[name].risk_pct_of_no_uav,
            f"{other}_risk_pct_of_no_uav": 100.0 * paths_risk(ctx_other, cps) / ctx_other.risk_model.no_uav_risk,
            "pos": ev.pos,
            "found_pct": ev.found_pct,
            "found_by_uav_pct": ev.found_by_uav_pct,
            "mean_time_to_find_s": ev.mean_time_to_find_s,
            "expected_time_to_find_s": ev.expected_time_to_find_s,
            "planning_time_s": plans[name].planning_time_s,
            "flight_length_m": float(sum(c.length_m for c in plans[name].checks)),
        }
        out.append((name, row, (ev.times_s, ev.found_fraction, ev.pos_over_time)))
    return out


def _mean(rows: list[dict[str, float]]) -> dict[str, float]:
    return {k: float(np.nanmean([r[k] for r in rows])) for k in rows[0]}


def format_table(result: dict[str, Any]) -> str:
    kind = result["risk_kind"]
    other = "paper" if kind == "weighted" else "weighted"
    head = (
        f"{'scenario':<10} {kind + ' risk %':>15} {other + ' risk %':>15} {'POS':>6} {'found %':>8} {'by UAV %':>8} "
        f"{'mean t find':>11} {'E[t find]':>10} {'flight m':>9} {'planning s':>10}"
    )
    lines = [
        f"{result['scenario']}: mean of {result['seeds']} seed(s); risk as % of no-UAV; people simulated by the "
        f"{result['evaluation_model']} model",
        head,
        "-" * len(head),
    ]
    for r in result["scenarios"]:
        lines.append(
            f"{r['name']:<10} {r['risk_pct_of_no_uav']:>15.1f} {r[other + '_risk_pct_of_no_uav']:>15.1f} "
            f"{r['pos']:>6.3f} {r['found_pct']:>8.1f} "
            f"{r['found_by_uav_pct']:>8.1f} {r['mean_time_to_find_s']:>10.0f}s {r['expected_time_to_find_s']:>9.0f}s "
            f"{r['flight_length_m']:>9.0f} {r['planning_time_s']:>10.2f}"
        )
    return "\n".join(lines)


def _pictures(curves: dict[str, Any], out: Path) -> None:
    from gcs.outputs.plots import plot_pos_over_time

    out.mkdir(parents=True, exist_ok=True)
    found = {n: (c[0][0], np.mean([x[1] for x in c], axis=0)) for n, c in curves.items()}
    pos = {n: (c[0][0], np.mean([x[2] for x in c], axis=0)) for n, c in curves.items()}
    plot_pos_over_time(found, "simulated people found (%)", out / "found_over_time.png")
    plot_pos_over_time(pos, "POS (%)", out / "pos_over_time.png")
