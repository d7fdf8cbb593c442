"""Where the ground teams will still search: their anticipated routes continued from where their GPS tracks
put them, the way and at the pace those tracks have been going.

The anticipated tracks (:mod:`planner.searcher`) are the teams' schedule. Teams set off late, walk slower or
faster, or take their sector from the other end, so by a later sortie the schedule says a team is where it is
not, and a plan that counts on the schedule's coverage still to come skips ground nobody will search. At a plan
time ``at_s`` (since the search start):

* **Matching.** Each anticipated searcher's route (its scheduled positions) is compared with each ground
  track's points of its last ``window_s``: the cost is the median distance from those points to the route;
  searchers and tracks are paired one to one at the least total cost
  (:func:`scipy.optimize.linear_sum_assignment`), a pair kept only within ``max_offset_m``.
* **Progress.** Each of those points is placed on the route at its nearest route vertex, read as *route time*
  (the schedule's time there, so the schedule's slower climbs and faster descents are kept). The rate is the
  least-squares slope of route time against real time: 1 on schedule, 0.75 for a team walking at three
  quarters of the pace, negative for a team walking its route backwards. It is bounded by ``max_rate``; a team
  not seen moving along its route (rate below ``min_rate``, or fewer than two points) is taken to go on at
  the schedule's pace.
* **Continuation.** From the track's last point, the route is followed at that rate, sampled at the
  schedule's own time step, until either end of the route; only the part after ``at_s`` is returned, its times
  since ``at_s``, as :func:`planner.searcher.tracks_from` returns the schedule's.

Searchers no track matches keep their schedule (:func:`planner.searcher.tracks_from`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree

from planner.errors import require
from planner.plan import TimedTrack
from planner.searcher import SearcherTrack, tracks_from

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class FollowParams:
    """How ground tracks correct the schedule (see the module docstring).

    window_s: the last part of a track its progress is read from; max_offset_m: the farthest (median) a track
    may lie from a route and still be that searcher's; min_rate, max_rate: route seconds per second below which a
    team counts as not seen moving, and the most it is taken to gain."""

    window_s: float = 600.0
    max_offset_m: float = 60.0
    min_rate: float = 0.2
    max_rate: float = 2.0

    def __post_init__(self) -> None:
        require(self.window_s > 0, "window_s", f"must be > 0 s, got {self.window_s}")
        require(self.max_offset_m > 0, "max_offset_m", f"must be > 0 m, got {self.max_offset_m}")
        require(0 <= self.min_rate < self.max_rate, "min_rate", "must be >= 0 and below max_rate")


def recent(track: TimedTrack, window_s: float) -> TimedTrack:
    """The points of ``track`` in the ``window_s`` before its last one."""
    keep = track.times_s >= track.times_s[-1] - window_s
    return TimedTrack(track.times_s[keep], track.positions_enu_m[keep], track.alt_agl_m[keep])


def route_trees(anticipated: Sequence[SearcherTrack]) -> list[cKDTree]:
    """A k-d tree of each anticipated route's positions (for matching and for placing points on the route)."""
    return [cKDTree(t.positions_enu_m) for t in anticipated]


def match_tracks(trees: Sequence[cKDTree], walked: Sequence[TimedTrack], params: FollowParams) -> dict[int, int]:
    """Anticipated searcher index (its route's tree in ``trees``) -> the index of its ground track, one to one,
    within ``max_offset_m``."""
    if not trees or not walked:
        return {}
    cost = np.empty((len(trees), len(walked)))
    for j, track in enumerate(walked):
        points = recent(track, params.window_s).positions_enu_m
        for i, tree in enumerate(trees):
            cost[i, j] = float(np.median(tree.query(points)[0]))
    rows, cols = linear_sum_assignment(cost)
    return {int(i): int(j) for i, j in zip(rows, cols, strict=True) if cost[i, j] <= params.max_offset_m}


def route_rate(route: SearcherTrack, tree: cKDTree, track: TimedTrack, params: FollowParams) -> tuple[float, float]:
    """Where the track's last point lies on the route (``tree``: its positions'), as route time, and the route
    seconds gained per second."""
    part = recent(track, params.window_s)
    _, nearest = tree.query(part.positions_enu_m)
    tau = route.times_s[nearest]
    rate = 1.0
    if len(part.times_s) >= 2 and float(np.ptp(part.times_s)) > 0:
        slope = float(np.polyfit(part.times_s - part.times_s[-1], tau, 1)[0])
        if abs(slope) >= params.min_rate:
            rate = float(np.clip(slope, -params.max_rate, params.max_rate))
    return float(tau[-1]), rate


def continue_route(route: SearcherTrack, tau_s: float, rate: float, from_s: float, at_s: float) -> SearcherTrack | None:
    """``route`` followed from route time ``tau_s`` at real time ``from_s``, ``rate`` route seconds per second,
    until an end of the route: the part from ``at_s`` on, times since ``at_s`` (``None``: nothing left)."""
    t0, t1 = float(route.times_s[0]), float(route.times_s[-1])
    left_s = (t1 - tau_s) / rate if rate > 0 else (tau_s - t0) / -rate
    step_s = float(np.median(np.diff(route.times_s))) if len(route.times_s) > 1 else 1.0
    times = np.arange(max(at_s, from_s), from_s + left_s + 1e-9, step_s)
    if len(times) < 2:
        return None
    along = np.clip(tau_s + rate * (times - from_s), t0, t1)
    xy = np.column_stack([np.interp(along, route.times_s, route.positions_enu_m[:, k]) for k in (0, 1)])
    return replace(route, times_s=times - at_s, positions_enu_m=xy)


def continue_searchers(
    anticipated: tuple[SearcherTrack, ...],
    walked: Sequence[TimedTrack],
    at_s: float,
    params: FollowParams | None = None,
) -> tuple[SearcherTrack, ...]:
    """The searchers' coverage still to come at ``at_s`` (see the module docstring): matched searchers
    continued from their ground tracks, the others on their schedule; times since ``at_s``."""
    params = params or FollowParams()
    seen = [part for t in walked for part in [t.until(at_s)] if part is not None]
    trees = route_trees(anticipated)
    pairs = match_tracks(trees, seen, params)
    out: list[SearcherTrack] = []
    for i, route in enumerate(anticipated):
        if i not in pairs:
            out.extend(tracks_from((route,), at_s))
            continue
        track = seen[pairs[i]]
        tau_s, rate = route_rate(route, trees[i], track, params)
        more = continue_route(route, tau_s, rate, float(track.times_s[-1]), at_s)
        if more is not None:
            out.append(more)
    return tuple(out)
