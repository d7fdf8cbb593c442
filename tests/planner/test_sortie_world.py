"""The world at a later sortie: the clock moved on, searchers cut, walkers resampled by a belief."""

from __future__ import annotations

import numpy as np
import pytest

from planner.errors import InvalidScenarioError
from planner.lost_person import WalkerTracks
from planner.plan import TimedTrack
from planner.sortie_world import resample_walkers, shifted_track


def test_a_track_until_a_time_keeps_what_was_covered_by_then() -> None:
    track = TimedTrack(np.array([0.0, 10.0, 20.0, 30.0]), np.arange(8.0).reshape(4, 2), np.full(4, 40.0))
    part = track.until(20.0)
    assert part is not None and part.times_s.tolist() == [0.0, 10.0, 20.0]
    assert np.array_equal(part.positions_enu_m, track.positions_enu_m[:3])
    assert track.until(5.0) is None  # one vertex covers nothing


def test_resampling_follows_the_weights_and_never_draws_a_zero_weight_walker() -> None:
    n = 1000
    positions = np.zeros((2, n, 2), dtype=np.float32)
    positions[:, :, 0] = np.arange(n, dtype=np.float32)
    walkers = WalkerTracks(np.array([0.0, 60.0]), positions, "test")
    weights = np.where(np.arange(n) < 500, 0.0, 1.0)
    weights[900:] = 3.0  # the last 100 carry 3 / (400 + 300) of the mass
    out = resample_walkers(walkers, weights, 7000, np.random.default_rng(0))
    ids = out.positions_enu_m[0, :, 0].astype(int)
    assert ids.min() >= 500
    share_last = np.mean(ids >= 900)
    assert share_last == pytest.approx(300.0 / 700.0, abs=1.0 / 7000 + 1e-9)  # systematic: within one draw
    with pytest.raises(InvalidScenarioError, match="weights"):
        resample_walkers(walkers, np.zeros(n), 10, np.random.default_rng(0))


def test_a_shifted_track_moves_in_time_only() -> None:
    track = TimedTrack(np.array([0.0, 5.0]), np.array([[0.0, 0.0], [5.0, 0.0]]), np.array([40.0, 40.0]))
    later = shifted_track(track, 600.0)
    assert later.times_s == pytest.approx([600.0, 605.0])
    assert np.array_equal(later.positions_enu_m, track.positions_enu_m)
