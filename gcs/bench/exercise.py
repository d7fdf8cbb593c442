"""``sar-gcs bench exercise``: whole incidents, sortie after sortie, under each planning policy.

Each incident (:mod:`gcs.bench.exercise_incident`) is a new world (the lost-person seed moves on) with its
own hidden people and ground teams who deviate from their assignments; every policy flies sortie after sortie
with battery swaps between them until the search ends (at most ``[exercise] max_sorties``), and is judged on
the same people. Ratios are paired over incidents (:mod:`gcs.bench.paired`). See docs/benchmarks.md "Exercise".

JSON (a contract): ``{"incidents": N, "policies": [{"name", "found_pct", "median_time_to_find_s",
"mean_time_to_find_s"}, ...], "replan_latency_s_median"}``; extra keys add context (``ratios``: each other
policy against ``replan`` with its interval and ``replan_reaches_its_final_share_s``, when replan's mean curve
has found as many as that policy does by the end, and ``median_time_cut`` with ``median_time_cut_ci95`` and
``median_time_cut_is_lower_bound``, how much sooner replan has found half of everyone searched for, the people
never found included (:mod:`gcs.bench.survival`; each policy's row has that time as
``median_time_to_find_all_s``, ``null`` beyond the horizon); ``found_pct_over_time``: the mean curves, per
minute, and ``found_pct_over_time_per_incident`` each incident's; ``sorties``: what each policy flew per
incident). ``median_time_to_find_s`` and ``mean_time_to_find_s`` are of the people found.
``replan_latency_s_median`` is, for the replan policy's later sorties, the median wall time from the sortie's
inputs (what was searched up to its launch) to its plan: the belief update and the planning, in process.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from gcs.bench.exercise_incident import POLICIES, Incident, PolicyRun
from gcs.bench.paired import ratio_ci, ratio_of_means
from gcs.bench.report import write_json
from gcs.bench.survival import HALF, half_found_s, median_cut, median_cut_ci, reaches_s
from gcs.config.load import SCENARIO_DIR, AppConfig, load_config
from gcs.progress import ConsoleProgress


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("exercise", help="whole simulated incidents, sortie after sortie, replan vs static vs patterns")
    p.add_argument("--scenario", type=Path, default=SCENARIO_DIR / "wide.toml")
    p.add_argument("--config", type=Path, action="append", default=[])
    p.add_argument("--incidents", type=int, default=50, help="simulated incidents (default 50)")
    p.add_argument("--policies", default=",".join(POLICIES), help=f"comma-separated, of {list(POLICIES)}")
    p.add_argument("--json", type=Path, default=None)
    p.add_argument("--out", type=Path, default=None, help="draw found_over_time.png here")
    p.add_argument("--jobs", type=int, default=1,
                   help="incidents simulated at once, a process each (default 1; timings share the cores)")  # fmt: skip
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    policies = [p.strip() for p in args.policies.split(",") if p.strip()]
    unknown = [p for p in policies if p not in POLICIES]
    if unknown or "replan" not in policies or args.incidents < 1:
        raise SystemExit(f"bench exercise: --policies must include 'replan' and name only {list(POLICIES)} "
                         f"(got {unknown or policies}); --incidents must be >= 1")  # fmt: skip
    if args.jobs < 1:
        raise SystemExit(f"bench exercise: --jobs must be >= 1, got {args.jobs}")
    t0 = time.perf_counter()
    config = load_config(args.scenario, *args.config)
    runs = _run_incidents(config, args.incidents, policies, args.jobs)
    latencies = [s.planning_time_s for r in runs for s in r["replan"].sorties[1:]]
    result = {"scenario": config.scenario.name, **summarise(runs, policies, latencies),
              "run_time_s": time.perf_counter() - t0}  # fmt: skip
    print(format_table(result))
    if args.json is not None:
        write_json(args.json, result)
    if args.out is not None:
        picture(runs, policies, result, args.out)
    return 0


def _run_incidents(config: AppConfig, n: int, policies: list[str], jobs: int) -> list[dict[str, PolicyRun]]:
    """Every policy on incidents ``0 .. n - 1``, in order; with ``jobs`` > 1 in that many processes."""
    if jobs == 1:
        progress = ConsoleProgress()
        runs = []
        for i in range(n):
            incident = Incident(config, i)
            runs.append({p: incident.run(p, _say(progress, i / n)) for p in policies})
        progress.close()
        return runs
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = [pool.submit(_one_incident, config, i, policies) for i in range(n)]
        out = []
        for i, future in enumerate(futures):
            out.append(future.result())
            print(f"bench exercise: incident {i + 1} of {n} done", file=sys.stderr, flush=True)
        return out


def _one_incident(config: AppConfig, index: int, policies: list[str]) -> dict[str, PolicyRun]:
    incident = Incident(config, index)
    return {p: incident.run(p) for p in policies}


def _say(progress: ConsoleProgress, fraction: float) -> Callable[[str], None]:
    return lambda text: progress(text, fraction)


def summarise(runs: list[dict[str, PolicyRun]], policies: list[str], latencies: list[float]) -> dict[str, Any]:
    """The contract's keys (see the module docstring) and the paired ratios against ``replan``."""
    times = runs[0]["replan"].times_s
    curves = {name: np.mean([r[name].found_fraction for r in runs], axis=0) for name in policies}
    rows = [{"name": name, "found_pct": 100.0 * float(c[-1]), **times_to_find(times, c),
             "median_time_to_find_all_s": half_found_s(times, c)} for name, c in curves.items()]  # fmt: skip
    replan = [r["replan"].found_pct for r in runs]
    ratios = {
        name: {"ratio": ratio_of_means(replan, other), "ratio_ci95": ratio_ci(replan, other),
               "replan_reaches_its_final_share_s": reaches_s(times, curves["replan"], float(curves[name][-1])),
               **_median_cut(runs, name, times, curves)}
        for name in policies
        if name != "replan"
        for other in [[r[name].found_pct for r in runs]]
    }  # fmt: skip
    sorties = [{name: [{"offset_s": s.offset_s, "label": s.label, "planning_time_s": s.planning_time_s}
                       for s in r[name].sorties] for name in policies} for r in runs]  # fmt: skip
    return {
        "incidents": len(runs),
        "policies": rows,
        "replan_latency_s_median": float(np.median(latencies)) if latencies else None,
        "ratios_replan_vs": ratios,
        "found_pct_per_incident": {name: [r[name].found_pct for r in runs] for name in policies},
        "found_pct_over_time": _over_time(times, curves),
        "found_pct_over_time_per_incident": [
            _over_time(times, {name: r[name].found_fraction for name in policies}) for r in runs
        ],
        "sorties": sorties,
    }


def _median_cut(runs: list[dict[str, PolicyRun]], name: str, times: np.ndarray,
                curves: dict[str, np.ndarray]) -> dict[str, Any]:  # fmt: skip
    """How much sooner replan has found half of everyone searched for than policy ``name`` (gcs.bench.survival)."""
    cut, censored = median_cut(times, curves["replan"], curves[name])
    ci = median_cut_ci(times, [r["replan"].found_fraction for r in runs], [r[name].found_fraction for r in runs])
    return {"median_time_cut": cut, "median_time_cut_ci95": ci, "median_time_cut_is_lower_bound": censored}


def _over_time(times_s: np.ndarray, curves: dict[str, np.ndarray], every_s: float = 60.0) -> dict[str, list[float]]:
    """The mean found-over-time curves (%), one value per ``every_s``, with their times."""
    step = max(1, round(every_s / float(times_s[1] - times_s[0]))) if len(times_s) > 1 else 1
    pick = np.unique(np.r_[np.arange(0, len(times_s), step), len(times_s) - 1])
    out = {"times_s": [float(t) for t in times_s[pick]]}
    out.update({name: [round(100.0 * float(v), 3) for v in c[pick]] for name, c in curves.items()})
    return out


def times_to_find(times_s: np.ndarray, found: np.ndarray) -> dict[str, float]:
    """Of the people found by the end: the median time to find (when half of them were found) and the mean."""
    total = float(found[-1])
    if total <= 1e-12:
        return {"median_time_to_find_s": float("nan"), "mean_time_to_find_s": float("nan")}
    median = float(times_s[int(np.searchsorted(found, 0.5 * total))])
    mean = float(np.diff(np.r_[0.0, found]) @ times_s / total)
    return {"median_time_to_find_s": median, "mean_time_to_find_s": mean}


def format_table(result: dict[str, Any]) -> str:
    lines = [f"bench exercise: {result['scenario']}, {result['incidents']} incidents",
             f"{'policy':<10} {'found %':>8} {'median find':>12} {'mean find':>10} {'half found':>10}"
             "  vs replan"]  # fmt: skip
    for row in result["policies"]:
        r = result["ratios_replan_vs"].get(row["name"])
        vs = "" if r is None else f"replan/{row['name']} {r['ratio']:.3f} {_interval(r['ratio_ci95'])}"
        if r is not None and r.get("replan_reaches_its_final_share_s") is not None:
            vs += f", its final share by replan at {_minutes(r['replan_reaches_its_final_share_s'])}"
        if r is not None and r.get("median_time_cut") is not None:
            at_least = ">= " if r["median_time_cut_is_lower_bound"] else ""
            ci = r["median_time_cut_ci95"]
            band = "" if ci is None else f" [{100 * ci[0]:.0f}, {100 * ci[1]:.0f}]"
            vs += f", half found {at_least}{100 * r['median_time_cut']:.0f} %{band} sooner"
        half = row.get("median_time_to_find_all_s")
        lines.append(f"{row['name']:<10} {row['found_pct']:8.1f} {_minutes(row['median_time_to_find_s']):>12} "
                     f"{_minutes(row['mean_time_to_find_s']):>10} {'> end' if half is None else _minutes(half):>10}  "
                     f"{vs}")  # fmt: skip
    latency = result["replan_latency_s_median"]
    lines.append(f"replan latency (belief update + plan) median: {'-' if latency is None else f'{latency:.1f} s'}")
    return "\n".join(lines)


def _interval(ci: tuple[float, float] | None) -> str:
    return "[-]" if ci is None else f"[{ci[0]:.3f}, {ci[1]:.3f}]"


def _minutes(seconds: float) -> str:
    return "-" if not math.isfinite(seconds) else f"{seconds / 60:.1f} min"


def picture(runs: list[dict[str, PolicyRun]], policies: list[str], result: dict[str, Any], out: Path) -> None:
    """The share of people found over the search, mean over incidents, per policy; a dot where each has found
    half of everyone searched for (``median_time_to_find_all_s``)."""
    from gcs.outputs.plots import plot_pos_over_time

    out.mkdir(parents=True, exist_ok=True)
    t = runs[0]["replan"].times_s
    curves = {name: (t, np.mean([r[name].found_fraction for r in runs], axis=0)) for name in policies}
    title = f"{result['scenario']}: {result['incidents']} simulated incidents, sortie after sortie"
    plot_pos_over_time(curves, "simulated people found (%)", out / "found_over_time.png", ("replan",), title,
                       level=HALF)  # fmt: skip
