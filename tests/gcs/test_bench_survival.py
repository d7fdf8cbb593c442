"""The median time to find over everyone searched for (``gcs.bench.survival``): the time half are found,
its cut against another policy (a lower bound when that one never finds half), and its bootstrap interval."""

from __future__ import annotations

import numpy as np
import pytest

from gcs.bench.exercise import times_to_find
from gcs.bench.survival import half_found_s, median_cut, median_cut_ci

T = np.arange(0.0, 101.0, 1.0)  # a 100 s horizon


def ramp(rate_per_s: float, cap: float = 1.0) -> np.ndarray:
    return np.minimum(rate_per_s * T, cap)


def test_half_found_is_the_first_time_the_curve_reaches_one_half() -> None:
    assert half_found_s(T, ramp(0.01)) == 50.0
    assert half_found_s(T, ramp(0.025)) == 20.0
    assert half_found_s(T, ramp(0.01, cap=0.45)) is None  # never half: beyond the horizon


def test_finding_more_people_late_moves_the_median_of_those_found_later_but_not_this_one() -> None:
    early = np.minimum(ramp(0.05), 0.6)  # 60 % found, all by 12 s
    more = np.where(T <= 12, early, np.minimum(0.6 + 0.01 * (T - 12), 0.9))  # the same, then 30 % more
    assert times_to_find(T, more)["median_time_to_find_s"] > times_to_find(T, early)["median_time_to_find_s"]
    assert half_found_s(T, more) == half_found_s(T, early) == 10.0
    cut, bound = median_cut(T, more, early)
    assert cut == 0.0 and not bound


def test_the_cut_against_a_policy_that_never_finds_half_is_a_lower_bound_at_the_horizon() -> None:
    cut, bound = median_cut(T, ramp(0.025), ramp(0.01))  # 20 s against 50 s
    assert cut == pytest.approx(0.6) and not bound
    cut, bound = median_cut(T, ramp(0.025), ramp(0.004))  # 20 s against beyond 100 s
    assert cut == pytest.approx(0.8) and bound
    assert median_cut(T, ramp(0.004), ramp(0.025)) == (None, False)  # the first never finds half


def test_the_interval_is_over_incidents_and_holds_the_estimate() -> None:
    rng = np.random.default_rng(3)
    rates = rng.uniform(0.015, 0.035, 30)
    a = [ramp(r) for r in rates]
    b = [ramp(r / 2) for r in rates]  # the same incidents, each half as fast
    cut, _ = median_cut(T, np.mean(a, axis=0), np.mean(b, axis=0))
    ci = median_cut_ci(T, a, b)
    assert ci is not None and ci[0] <= cut <= ci[1]
    assert 0.3 < ci[0] <= ci[1] < 0.7  # about one half, as each incident's pair says
    assert median_cut_ci(T, a, a) == (0.0, 0.0)
    assert median_cut_ci(T, a[:1], b[:1]) is None  # one incident: no interval
