"""The daemon's clock: the wall clock in operations, a faster one for simulated incidents."""

from __future__ import annotations

import time

import pytest

from gcs.service.times import Clock, now_us


def test_the_default_clock_is_the_wall_clock() -> None:
    before = now_us()
    got = Clock().now_us()
    assert before <= got <= now_us()


def test_a_fast_clock_runs_rate_times_faster_from_its_start() -> None:
    clock = Clock(rate=60.0)
    start, wall0 = clock.now_us(), time.monotonic()
    assert abs(start - now_us()) < 200_000  # it starts at the wall time
    time.sleep(0.2)
    elapsed_us = clock.now_us() - start
    wall_us = (time.monotonic() - wall0) * 1e6
    assert 0.95 * 60.0 * 0.2e6 <= elapsed_us <= 60.0 * wall_us + 1e5


def test_a_held_clock_stands_still_and_runs_on_from_there() -> None:
    clock = Clock(rate=100.0)
    clock.hold()
    held = clock.now_us()
    time.sleep(0.05)
    assert clock.now_us() == held
    clock.release()
    time.sleep(0.05)
    assert 0.9 * 100.0 * 0.05e6 <= clock.now_us() - held <= 100.0 * 0.5e6
    with pytest.raises(ValueError, match="wall clock"):
        Clock().hold()
