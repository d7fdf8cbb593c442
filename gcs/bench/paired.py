"""Paired comparisons over seeds: the ratio of two methods' mean scores and its 95 % interval.

Each seed is one world (lost-person seed) with its own evaluation people, judged for both methods, so the two
scores of a seed are a pair. The ratio reported is the ratio of the means ``R = mean(a) / mean(b)``.

* :func:`ratio_ci` (the interval reported): the ratio estimator's linearisation (delta method) with Student's t.
  The per-seed residuals ``d_i = a_i - R b_i`` carry the pairing (what both methods share in a seed cancels);
  ``se(R) = sd(d) / (sqrt(n) mean(b))`` and the interval is ``R +- t(0.975, n - 1) se(R)``.
* :func:`bootstrap_ratio_ci` (a cross-check): the percentile interval of ``sum(a*) / sum(b*)`` over resamples
  of whole seeds (pairs kept together).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import stats


def ratio_of_means(a: Sequence[float], b: Sequence[float]) -> float:
    """``mean(a) / mean(b)`` (nan where ``mean(b)`` is 0)."""
    mb = float(np.mean(b))
    return float(np.mean(a)) / mb if mb != 0 else float("nan")


def ratio_ci(a: Sequence[float], b: Sequence[float], level: float = 0.95) -> tuple[float, float] | None:
    """Paired ``level`` interval of ``mean(a) / mean(b)`` (delta method, t with ``n - 1`` degrees of freedom);
    ``None`` with fewer than two pairs or ``mean(b) = 0``."""
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if len(x) != len(y):
        raise ValueError(f"paired samples need equal lengths, got {len(x)} and {len(y)}")
    n = len(x)
    mb = float(y.mean()) if n else 0.0
    if n < 2 or mb == 0:
        return None
    r = float(x.mean()) / mb
    se = float(np.std(x - r * y, ddof=1)) / (math.sqrt(n) * abs(mb))
    half = float(stats.t.ppf(0.5 + level / 2.0, n - 1)) * se
    return (r - half, r + half)


def bootstrap_ratio_ci(
    a: Sequence[float], b: Sequence[float], level: float = 0.95, resamples: int = 10000, seed: int = 0
) -> tuple[float, float] | None:
    """Percentile bootstrap of ``sum(a) / sum(b)`` over seeds resampled in pairs; ``None`` with fewer than
    two pairs."""
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if len(x) < 2 or len(x) != len(y):
        return None
    pick = np.random.default_rng(seed).integers(0, len(x), (resamples, len(x)))
    den = y[pick].sum(axis=1)
    ratios = x[pick].sum(axis=1)[den != 0] / den[den != 0]
    if len(ratios) == 0:
        return None
    lo, hi = np.quantile(ratios, [0.5 - level / 2.0, 0.5 + level / 2.0])
    return (float(lo), float(hi))
