"""``sar-gcs bench paper``: every method and every classic pattern, judged on people the planner did not plan for.

For each seed (a new world: the lost-person seed moves on, and new evaluation people): plan the methods (no
UAVs, manual, RRT*, the risk planner, the POS planner) and every variant of every classic pattern
(``[evaluation.patterns]``), all on the UAVs' whole budgets; judge each plan under every combination of
``[evaluation.robustness]`` (people, detection curve, searchers) on the same people (:mod:`gcs.bench.paper_seed`).
Then keep each pattern's best variant in hindsight, and compare ``--method`` with the best pattern seed by seed
(:mod:`gcs.bench.paper_summary`, :mod:`gcs.bench.paired`); beside them, an upper bound on what any plan could
find (:mod:`gcs.bench.paper_bound`). See docs/benchmarks.md.

JSON (a contract): ``{"scenarios": [{"name", "risk_pct_of_no_uav", "pos", "found_pct", "mean_time_to_find_s",
"planning_time_s", ...}, ...], "seeds": N, "best_pattern": {"name", "variant", "found_pct"},
"ratio_vs_best_pattern", "ratio_ci95": [lo, hi], "robustness": [{"combination": {"people", "detection",
"searchers"}, "best_pattern", "ratio_vs_best_pattern", "ratio_ci95", "method_found_pct"}, ...], "bound":
{"belief_found_pct", "known_model_found_pct", "no_uav_found_pct", "cell_m", "effort_alt_agl_m",
"ratio_belief_vs_best_pattern", "ratio_known_model_vs_best_pattern"}}`` (:mod:`gcs.bench.paper_bound`); extra
keys add context.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from gcs.bench.paper_seed import METHOD_ORDER, SeedResult, run_seed
from gcs.bench.paper_summary import best_variants, by_label, summarise
from gcs.bench.report import write_json
from gcs.config.load import DEFAULT_SCENARIO, AppConfig, load_config
from gcs.progress import ConsoleProgress


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("paper", help="every method and classic pattern on unplanned-for people, paired over seeds")
    p.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO)
    p.add_argument("--config", type=Path, action="append", default=[])
    p.add_argument("--json", type=Path, default=None)
    p.add_argument("--seeds", type=int, default=10, help="worlds (lost-person seeds) to average over (default 10)")
    p.add_argument("--method", choices=[m for m in METHOD_ORDER if m != "no_uav"], default="pos",
                   help="the method compared with the best pattern (default pos)")  # fmt: skip
    p.add_argument("--out", type=Path, default=None, help="draw found_over_time.png and pos_over_time.png here")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    config = load_config(args.scenario, *args.config)
    progress = ConsoleProgress()
    results = [run_seed(config, seed, METHOD_ORDER, progress) for seed in range(args.seeds)]
    progress.close()
    result = {**context(config), **summarise(results, args.method), "run_time_s": time.perf_counter() - t0}
    print(format_table(result))
    if args.json is not None:
        write_json(args.json, result)
    if args.out is not None:
        pictures(results, result, args.out)
    return 0


def context(config: AppConfig) -> dict[str, Any]:
    import torch

    return {
        "scenario": config.scenario.name,
        "risk_kind": config.planner.risk.kind,
        "evaluation_model": config.evaluation.lost_person_model,
        "torch_threads": torch.get_num_threads(),  # planning times (and the time-budgeted planners) depend on it
    }


def _num(value: Any, fmt: str, width: int) -> str:
    return f"{value:{width}{fmt}}" if isinstance(value, float) and math.isfinite(value) else f"{'-':>{width}}"


def _ci(ci: list[float] | None) -> str:
    return f"[{ci[0]:.2f}, {ci[1]:.2f}]" if ci else "[-]"


def format_table(result: dict[str, Any]) -> str:
    kind = result["risk_kind"]
    other = "paper" if kind == "weighted" else "weighted"
    h = result["headline_combination"]
    head = (
        f"{'scenario':<40} {kind + ' risk %':>15} {other + ' risk %':>13} {'POS':>6} {'found %':>8} {'by UAV %':>8} "
        f"{'mean t find':>11} {'E[t find]':>10} {'flight m':>9} {'planning s':>10}"
    )
    lines = [
        f"{result['scenario']}: mean of {result['seeds']} seed(s); risk as % of no-UAV; POS on the planning belief; "
        f"found % of people from the {h['people']} model, {h['detection']} detection, {h['searchers']} searchers",
        head,
        "-" * len(head),
    ]
    for r in result["scenarios"]:
        label = r["variant"] if r["variant"] != r["name"] else r["name"]
        risks = f"{_num(r['risk_pct_of_no_uav'], '.1f', 15)} {_num(r[other + '_risk_pct_of_no_uav'], '.1f', 13)}"
        lines.append(
            f"{label:<40} {risks} "
            f"{_num(r['pos'], '.3f', 6)} {_num(r['found_pct'], '.1f', 8)} {_num(r['found_by_uav_pct'], '.1f', 8)} "
            f"{_num(r['mean_time_to_find_s'], '.0f', 10)}s {_num(r['expected_time_to_find_s'], '.0f', 9)}s "
            f"{_num(r['flight_length_m'], '.0f', 9)} {_num(r['planning_time_s'], '.2f', 10)}"
        )
    b = result["best_pattern"]
    lines += [
        "",
        f"best pattern (in hindsight): {b['variant']} at {b['found_pct']:.1f} % found; "
        f"{result['method']} / best pattern = {result['ratio_vs_best_pattern']:.3f} "
        f"95 % CI {_ci(result['ratio_ci95'])} (bootstrap {_ci(result['ratio_ci95_bootstrap'])})",
        "every method / best pattern: "
        + ", ".join(
            f"{m} {v['ratio_vs_best_pattern']:.3f} {_ci(v['ratio_ci95'])}"
            for m, v in result["methods_vs_best_pattern"].items()
        ),
        format_bound(result),
        "",
        format_robustness(result),
    ]
    return "\n".join(lines)


def format_bound(result: dict[str, Any]) -> str:
    """The upper bound on any plan (optimal allocation of the team's effort; no transit, turns or continuity)."""
    b = result.get("bound")
    if not b:
        return ""
    return (
        f"upper bound on any plan (optimal allocation of the team's effort at {b['effort_alt_agl_m']:.0f} m AGL in "
        f"{b['cell_m']:g} m cells; no transit, turns or path continuity):\n  "
        f"allocated on the planning belief {_num(b['belief_found_pct'], '.1f', 0)} % found "
        f"({_num(b['ratio_belief_vs_best_pattern'], '.3f', 0)} x best pattern), "
        f"on the evaluation's own model {_num(b['known_model_found_pct'], '.1f', 0)} % "
        f"({_num(b['ratio_known_model_vs_best_pattern'], '.3f', 0)} x), "
        f"searchers only {_num(b['no_uav_found_pct'], '.1f', 0)} %"
    )


def format_robustness(result: dict[str, Any]) -> str:
    head = (
        f"{'people':<10} {'detection':<13} {'searchers':<14} {'best pattern (variant)':<40} {'pattern %':>9} "
        f"{result['method'] + ' %':>8} {'ratio':>6} {'95 % CI':>14}"
    )
    lines = [head, "-" * len(head)]
    for r in result["robustness"]:
        c, b = r["combination"], r["best_pattern"]
        lines.append(
            f"{c['people']:<10} {c['detection']:<13} {c['searchers']:<14} {b['variant']:<40} {b['found_pct']:>9.1f} "
            f"{r['method_found_pct']:>8.1f} {r['ratio_vs_best_pattern']:>6.3f} {_ci(r['ratio_ci95']):>14}"
        )
    return "\n".join(lines)


def pictures(results: list[SeedResult], result: dict[str, Any], out: Path) -> None:
    """Found share and belief POS over time (headline combination, mean over seeds): the method, the best
    pattern, the other methods and the other patterns' kept variants."""
    from gcs.outputs.plots import plot_pos_over_time

    out.mkdir(parents=True, exist_ok=True)
    labels = by_label(results)
    kept = best_variants(results, results[0].headline)
    best = result["best_pattern"]["variant"]
    order = [result["method"], best] + [m for m in METHOD_ORDER if m in labels and m != result["method"]]
    order += [v for v in kept.values() if v != best]
    t = results[0].times_s
    found = {_legend(v, result): (t, np.mean([p.found_curve for p in labels[v]], axis=0)) for v in order}
    pos = {_legend(v, result): (t, np.mean([p.pos_curve for p in labels[v]], axis=0)) for v in order}
    bold = (_legend(result["method"], result), _legend(best, result))
    h = result["headline_combination"]
    title = (f"{result['scenario']}, mean of {result['seeds']} seeds: people from the {h['people']} model, "
             f"{h['detection']} detection, {h['searchers']} searchers")  # fmt: skip
    plot_pos_over_time(found, "simulated people found (%)", out / "found_over_time.png", bold, title)
    plot_pos_over_time(pos, "POS on the planning belief (%)", out / "pos_over_time.png", bold, title)


def _legend(label: str, result: dict[str, Any]) -> str:
    if label == result["method"]:
        return f"{label} (method)"
    return f"{label} (best pattern)" if label == result["best_pattern"]["variant"] else label
