"""The teams' coverage still to come, continued from their ground tracks (planner.searcher_progress)."""

from __future__ import annotations

import numpy as np
import pytest

from planner.plan import TimedTrack
from planner.searcher import SearcherTrack, tracks_from
from planner.searcher_progress import FollowParams, continue_searchers, match_tracks, route_trees

STEP_S = 2.0
SPEED_M_S = 1.4


def lanes(x0_m: float, lane_gap_m: float = 60.0, n: int = 4, length_m: float = 800.0) -> np.ndarray:
    """A boustrophedon of ``n`` lanes northwards from (x0, 0), ``lane_gap_m`` apart."""
    points = []
    for k in range(n):
        x = x0_m + k * lane_gap_m
        ys = (0.0, length_m) if k % 2 == 0 else (length_m, 0.0)
        points += [(x, ys[0]), (x, ys[1])]
    return np.asarray(points)


def walk(polyline: np.ndarray, speed_m_s: float, start_s: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Times (since the search start) and positions of walking ``polyline`` at ``speed_m_s`` from ``start_s``."""
    seg = np.linalg.norm(np.diff(polyline, axis=0), axis=1)
    along = np.r_[0.0, np.cumsum(seg)]
    times = np.arange(0.0, along[-1] / speed_m_s + 1e-9, STEP_S)
    d = times * speed_m_s
    xy = np.column_stack([np.interp(d, along, polyline[:, k]) for k in (0, 1)])
    return times + start_s, xy


def schedule(searcher_id: str, polyline: np.ndarray) -> SearcherTrack:
    times, xy = walk(polyline, SPEED_M_S)
    return SearcherTrack(searcher_id, "A", times, xy, polyline, True)


def gps(times: np.ndarray, xy: np.ndarray, until_s: float) -> TimedTrack:
    keep = times <= until_s
    return TimedTrack(times[keep], xy[keep], np.zeros(int(keep.sum())))


def position_at(track: SearcherTrack, t_s: float) -> np.ndarray:
    return np.array([np.interp(t_s, track.times_s, track.positions_enu_m[:, k]) for k in (0, 1)])


def test_a_team_on_schedule_is_continued_as_its_schedule() -> None:
    route = schedule("A-1", lanes(0.0))
    at_s = 1200.0
    [followed] = continue_searchers((route,), [gps(route.times_s, route.positions_enu_m, at_s)], at_s)
    [planned] = tracks_from((route,), at_s)
    for t in (0.0, 300.0, 900.0, 1500.0):
        assert np.linalg.norm(position_at(followed, t) - position_at(planned, t)) < 3.0
    assert followed.times_s[-1] == pytest.approx(planned.times_s[-1], abs=2 * STEP_S)


def test_a_late_slow_team_is_continued_from_where_it_is_at_its_own_pace() -> None:
    polyline = lanes(0.0)
    route = schedule("A-1", polyline)
    real_t, real_xy = walk(polyline, 0.75 * SPEED_M_S, start_s=900.0)  # 15 min late at 3/4 of the pace
    at_s = 1800.0
    [followed] = continue_searchers((route,), [gps(real_t, real_xy, at_s)], at_s)
    [planned] = tracks_from((route,), at_s)
    for t in (0.0, 600.0, 1800.0):
        truth = np.array([np.interp(at_s + t, real_t, real_xy[:, k]) for k in (0, 1)])
        assert np.linalg.norm(position_at(followed, t) - truth) < 5.0
        if t < 600.0:  # the schedule says the team is 1,575 m further along its route
            assert np.linalg.norm(position_at(planned, t) - truth) > 100.0
    # the rest of the route takes the team a third longer than the schedule says
    assert followed.times_s[-1] == pytest.approx(real_t[-1] - at_s, abs=3 * STEP_S)


def test_a_team_walking_its_route_backwards_is_continued_backwards() -> None:
    polyline = lanes(0.0)
    route = schedule("A-1", polyline)
    real_t, real_xy = walk(polyline[::-1], 1.25 * SPEED_M_S)  # from the far end, faster
    at_s = 1500.0
    [followed] = continue_searchers((route,), [gps(real_t, real_xy, at_s)], at_s)
    for t in (0.0, 600.0, 1200.0):
        truth = np.array([np.interp(at_s + t, real_t, real_xy[:, k]) for k in (0, 1)])
        assert np.linalg.norm(position_at(followed, t) - truth) < 5.0
    assert np.linalg.norm(followed.positions_enu_m[-1] - polyline[0]) < 5.0  # it ends at the route's start


def test_two_teams_on_interleaved_lanes_each_follow_their_own_route() -> None:
    routes = (schedule("A-1", lanes(0.0, 120.0)), schedule("A-2", lanes(60.0, 120.0)))
    tracks = [gps(r.times_s + 300.0, r.positions_enu_m, 1800.0) for r in routes[::-1]]  # listed the other way round
    assert match_tracks(route_trees(routes), tracks, FollowParams()) == {0: 1, 1: 0}
    far = gps(routes[0].times_s, routes[0].positions_enu_m + [5000.0, 0.0], 1800.0)
    assert match_tracks(route_trees(routes), [far], FollowParams()) == {}  # nowhere near a route: nobody's track


def test_searchers_without_a_track_keep_their_schedule_and_a_finished_team_covers_nothing_more() -> None:
    routes = (schedule("A-1", lanes(0.0, n=2)), schedule("A-2", lanes(400.0, n=6)))
    at_s = routes[0].times_s[-1] + 60.0  # A-1's team has walked its whole route by now, on time
    done = gps(routes[0].times_s, routes[0].positions_enu_m, at_s)
    assert len(continue_searchers(routes, [done], 600.0)) == 2  # at 600 s both still have ground to cover
    [rest] = continue_searchers(routes, [done], at_s)  # A-1 has nothing left; A-2 (no track) by its schedule
    [planned] = tracks_from(routes[1:], at_s)
    assert rest.searcher_id == "A-2"
    np.testing.assert_array_equal(rest.times_s, planned.times_s)
    np.testing.assert_array_equal(rest.positions_enu_m, planned.positions_enu_m)


def test_a_team_not_seen_moving_goes_on_at_the_schedules_pace_from_where_it_stands() -> None:
    route = schedule("A-1", lanes(0.0))
    stand = route.positions_enu_m[300]  # 600 s along the route, standing there for ten minutes
    times = np.arange(1200.0, 1800.0 + 1e-9, 10.0)
    track = TimedTrack(times, np.tile(stand, (len(times), 1)), np.zeros(len(times)))
    [followed] = continue_searchers((route,), [track], 1800.0)
    assert np.linalg.norm(followed.positions_enu_m[0] - stand) < 3.0
    assert np.linalg.norm(position_at(followed, 600.0) - route.positions_enu_m[600]) < 3.0
