"""Seeds of ``sar-gcs bench paper`` -> its table: rows, the best pattern in hindsight, paired ratios.

For each pattern and each combination the variant kept is the one with the highest mean found % over all seeds
(among the variants flown in every seed): one fixed choice a pilot could have made, picked with hindsight, which
favours the patterns. The best pattern of a combination is the pattern whose kept variant finds most; the method
is compared with it seed by seed (:mod:`gcs.bench.paired`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from gcs.bench.paired import bootstrap_ratio_ci, ratio_ci, ratio_of_means
from gcs.bench.paper_bound import summarise_bound
from gcs.bench.paper_seed import METHOD_ORDER, PlanScores, SeedResult
from gcs.planning.evaluation import Combination
from planner.patterns import PATTERNS

INTERVAL = (
    "paired over seeds: ratio of the mean found % (method / best pattern), 95 % interval by the delta method "
    "(per-seed residuals a_i - R b_i, Student t with n - 1 df); ratio_ci95_bootstrap: percentile bootstrap "
    "of the same ratio over seeds resampled in pairs (10,000 resamples)"
)


def by_label(results: list[SeedResult]) -> dict[str, list[PlanScores]]:
    """Per plan label, its scores in every seed it was flown in (seed order)."""
    out: dict[str, list[PlanScores]] = {}
    for r in results:
        for p in r.plans:
            out.setdefault(p.variant, []).append(p)
    return out


def found_per_seed(plans: list[PlanScores], combination: Combination) -> list[float]:
    return [p.scores[combination]["found_pct"] for p in plans]


def best_variants(results: list[SeedResult], combination: Combination) -> dict[str, str]:
    """Per pattern, the label of its variant with the highest mean found % under ``combination`` among those
    flown in every seed (patterns with no such variant are left out)."""
    n = len(results)
    labels = by_label(results)
    best: dict[str, tuple[float, str]] = {}
    for label, plans in labels.items():
        name = plans[0].name
        if name not in PATTERNS or len(plans) < n:
            continue
        mean = float(np.mean(found_per_seed(plans, combination)))
        if name not in best or mean > best[name][0]:
            best[name] = (mean, label)
    return {name: best[name][1] for name in PATTERNS if name in best}


def comparison(results: list[SeedResult], method: str, combination: Combination) -> dict[str, Any]:
    """The method against the best pattern (in hindsight) under ``combination``."""
    labels = by_label(results)
    kept = best_variants(results, combination)
    patterns = {name: float(np.mean(found_per_seed(labels[v], combination))) for name, v in kept.items()}
    top = max(patterns, key=lambda k: patterns[k])
    a = found_per_seed(labels[method], combination)
    b = found_per_seed(labels[kept[top]], combination)
    return {
        "best_pattern": {"name": top, "variant": kept[top], "found_pct": patterns[top]},
        "ratio_vs_best_pattern": ratio_of_means(a, b),
        "ratio_ci95": _pair(ratio_ci(a, b)),
        "ratio_ci95_bootstrap": _pair(bootstrap_ratio_ci(a, b)),
        "ratio_per_seed": [x / y if y else None for x, y in zip(a, b, strict=True)],
        "method_found_pct": float(np.mean(a)),
        "patterns": {name: {"variant": kept[name], "found_pct": patterns[name]} for name in kept},
    }


def row(plans: list[PlanScores], combination: Combination) -> dict[str, Any]:
    """Means over seeds of one plan label's figures (scores under ``combination``)."""
    keys = list(plans[0].plan) + list(plans[0].scores[combination])
    values = {**{k: [p.plan[k] for p in plans] for k in plans[0].plan},
              **{k: [p.scores[combination][k] for p in plans] for k in plans[0].scores[combination]}}  # fmt: skip
    out: dict[str, Any] = {"name": plans[0].name, "variant": plans[0].variant}
    for k in keys:
        finite = [v for v in values[k] if math.isfinite(v)]
        out[k] = float(np.mean(finite)) if finite else None
    out["found_pct_per_seed"] = values["found_pct"]
    out["seeds_flown"] = len(plans)
    return out


def summarise(results: list[SeedResult], method: str) -> dict[str, Any]:
    """The ``bench paper`` result (without the run's context keys): rows, best pattern, ratios, robustness."""
    head = results[0].headline
    labels = by_label(results)
    kept = best_variants(results, head)
    methods = [m for m in METHOD_ORDER if m in labels]
    rows = [row(labels[m], head) for m in methods] + [row(labels[kept[p]], head) for p in kept]
    main = comparison(results, method, head)
    robustness = []
    for combination in results[0].plans[0].scores:
        c = comparison(results, method, combination)
        people, detection, searchers = combination
        robustness.append({"combination": {"people": people, "detection": detection, "searchers": searchers}, **c})
    return {
        "method": method,
        "scenarios": rows,
        "seeds": len(results),
        "headline_combination": {"people": head[0], "detection": head[1], "searchers": head[2]},
        **{
            k: main[k]
            for k in ("best_pattern", "ratio_vs_best_pattern", "ratio_ci95", "ratio_ci95_bootstrap", "ratio_per_seed")
        },  # fmt: skip
        "ratio_interval": INTERVAL,
        "methods_vs_best_pattern": {m: _versus(labels, m, kept[main["best_pattern"]["name"]], head) for m in methods},
        "variants_flown": {
            p: sum(1 for plans in labels.values() if plans[0].name == p and len(plans) == len(results))
            for p in PATTERNS
        },
        "variants_left_out": sorted(
            label for label, plans in labels.items() if plans[0].name in PATTERNS and len(plans) < len(results)
        ),
        "robustness": robustness,
        "bound": summarise_bound([r.bound for r in results], main["best_pattern"]["found_pct"]),
    }


def _versus(labels: dict[str, list[PlanScores]], method: str, pattern: str, combination: Combination) -> dict[str, Any]:
    """Any method against the headline's best pattern variant: ratio of mean found % and its paired interval."""
    a, b = found_per_seed(labels[method], combination), found_per_seed(labels[pattern], combination)
    return {"ratio_vs_best_pattern": ratio_of_means(a, b), "ratio_ci95": _pair(ratio_ci(a, b))}


def _pair(ci: tuple[float, float] | None) -> list[float] | None:
    return None if ci is None else [ci[0], ci[1]]
