"""The world at a later sortie: the clock moved on, searchers cut, walkers resampled by a belief."""

from __future__ import annotations

import numpy as np
import pytest

from planner.errors import InvalidScenarioError
from planner.lost_person import WalkerTracks
from planner.plan import TimedTrack
from planner.searcher import SearcherTrack
from planner.sortie_world import resample_walkers, searcher_from, shifted_track


def _searcher(times: list[float]) -> SearcherTrack:
    t = np.asarray(times)
    positions = np.column_stack([t * 1.5, 10.0 + 0.0 * t])
    return SearcherTrack("s1", "A", t, positions, positions[[0, -1]], True)


def test_a_searcher_cut_at_the_offset_is_where_it_would_be_then_and_keeps_walking() -> None:
    track = _searcher([0.0, 100.0, 200.0, 300.0])
    later = searcher_from(track, 150.0)
    assert later is not None
    assert later.times_s[0] == 0.0 and later.times_s[-1] == pytest.approx(150.0)
    assert later.positions_enu_m[0] == pytest.approx([225.0, 10.0])  # interpolated at 150 s
    # every later vertex keeps its position, 150 s earlier on the new clock
    assert later.positions_enu_m[1:] == pytest.approx(track.positions_enu_m[2:])
    assert later.times_s[1:] == pytest.approx(track.times_s[2:] - 150.0)
    assert searcher_from(track, 300.0) is None  # done by then: nothing left to anticipate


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
