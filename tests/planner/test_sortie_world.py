"""The world at a later sortie: the clock moved on, searchers cut."""

from __future__ import annotations

import numpy as np
import pytest

from planner.plan import TimedTrack
from planner.sortie_world import shifted_track


def test_a_track_until_a_time_keeps_what_was_covered_by_then() -> None:
    track = TimedTrack(np.array([0.0, 10.0, 20.0, 30.0]), np.arange(8.0).reshape(4, 2), np.full(4, 40.0))
    part = track.until(20.0)
    assert part is not None and part.times_s.tolist() == [0.0, 10.0, 20.0]
    assert np.array_equal(part.positions_enu_m, track.positions_enu_m[:3])
    assert track.until(5.0) is None  # one vertex covers nothing


def test_a_shifted_track_moves_in_time_only() -> None:
    track = TimedTrack(np.array([0.0, 5.0]), np.array([[0.0, 0.0], [5.0, 0.0]]), np.array([40.0, 40.0]))
    later = shifted_track(track, 600.0)
    assert later.times_s == pytest.approx([600.0, 605.0])
    assert np.array_equal(later.positions_enu_m, track.positions_enu_m)
