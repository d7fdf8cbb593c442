"""The median time to find over everyone searched for, the people never found included.

The median time to find of the people *found* compares different people under two policies: a policy that
also finds the people another never finds, late in the search, gets the later median for it. Over all the
people searched for, each never found counting as found after the horizon (a survival median), the median
is the time by which half of them have been found: where the mean found-over-time curve first reaches one
half, or beyond the horizon (``None``) when it does not. A policy's cut of it against another's,
``1 - t_a / t_b``, is a lower bound when ``t_b`` lies beyond the horizon (``t_b`` is then taken as the
horizon: the true cut is at least that). Its interval is the percentile bootstrap over incidents, the two
policies' curves of an incident resampled together.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

HALF = 0.5


def reaches_s(times_s: FloatArray, found: FloatArray, share: float) -> float | None:
    """The first time ``found`` (a share found over time, 0..1) reaches ``share``; ``None`` if it never does."""
    hit = np.flatnonzero(np.asarray(found) >= share - 1e-12)
    return float(times_s[hit[0]]) if len(hit) else None


def half_found_s(times_s: FloatArray, found: FloatArray) -> float | None:
    """The first time ``found`` reaches one half (the median over everyone); ``None`` if it never does."""
    return reaches_s(times_s, found, HALF)


def median_cut(times_s: FloatArray, a: FloatArray, b: FloatArray) -> tuple[float | None, bool]:
    """(``1 - t_a / t_b``, whether ``t_b`` lay beyond the horizon so that the cut is a lower bound) for the
    half-found times of the curves ``a`` and ``b``; (None, ...) when ``a`` never finds half."""
    t_a, t_b = _half_times(times_s, np.asarray([a, b], dtype=np.float64))
    censored = bool(np.isinf(t_b))
    if np.isinf(t_a):
        return None, censored
    return float(_cut(times_s, t_a, t_b)), censored


def median_cut_ci(
    times_s: FloatArray,
    a: Sequence[FloatArray],
    b: Sequence[FloatArray],
    level: float = 0.95,
    resamples: int = 2000,
    seed: int = 0,
) -> tuple[float, float] | None:
    """Percentile bootstrap interval of :func:`median_cut` over incidents (``a[i]`` and ``b[i]``: the two
    policies' curves on incident ``i``, resampled together); ``None`` with fewer than two incidents or when
    ``a``'s mean curve never finds half in most resamples."""
    ca, cb = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    n = len(ca)
    if n < 2 or ca.shape != cb.shape:
        return None
    pick = np.random.default_rng(seed).integers(0, n, (resamples, n))
    weights = np.zeros((resamples, n))
    np.add.at(weights, (np.arange(resamples)[:, None], pick), 1.0 / n)
    t_a, t_b = _half_times(times_s, weights @ ca), _half_times(times_s, weights @ cb)
    ok = np.isfinite(t_a)
    if ok.sum() < resamples / 2:
        return None
    lo, hi = np.quantile(_cut(times_s, t_a[ok], t_b[ok]), [0.5 - level / 2.0, 0.5 + level / 2.0])
    return (float(lo), float(hi))


def _cut(times_s: FloatArray, t_a: FloatArray, t_b: FloatArray) -> FloatArray:
    """``1 - t_a / t_b``, the horizon standing in for a ``t_b`` beyond it (``inf``)."""
    return 1.0 - t_a / np.minimum(t_b, float(times_s[-1]))


def _half_times(times_s: FloatArray, curves: FloatArray) -> FloatArray:
    """Per row of ``curves``: the first time it reaches one half, ``inf`` where it never does."""
    reached = curves >= HALF - 1e-12
    first = np.argmax(reached, axis=1)
    return np.where(reached.any(axis=1), np.asarray(times_s, dtype=np.float64)[first], np.inf)
