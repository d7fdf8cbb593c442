"""Human searcher model (Cangan et al. 2020, section II-A): anticipated, time-stamped ground tracks.

Each sector's team walks a lawnmower from the sector entry to its exit: ``searcher_count *
lanes_per_searcher`` lanes along the sector's long axis, interleaved between searchers (searcher ``k``
takes lanes ``k, k + n, k + 2n, ...``), each searcher starting at the entry and ending at the exit.

Every searcher is a self-propelled particle heading for its current waypoint, which advances once the
searcher is within ``capture_radius_m``. Two modes, with hysteresis on the local slope:

* waypoint mode: walk straight at the searcher's speed (optionally slowed by slope with Tobler's
  hiking function, normalised to the nominal speed on the flat and floored at a quarter of it);
* gradient mode, on when the slope exceeds ``gradient_on_slope_deg`` and off below
  ``gradient_off_slope_deg``: the uphill component of the heading is removed and a small downhill push
  added, so the searcher skirts ground too steep to climb.

Tenacity: while a searcher has not come closer to its waypoint for ``stuck_time_s``, both thresholds
rise by ``tenacity_deg_per_min`` per minute, until it pushes straight through (escaping trenches and
other local minima). Searchers never leave the search area. The raised thresholds hold until the
waypoint is reached (resetting them on the first metre of progress would send the searcher straight
back into the trap). Times are seconds since the search start.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from planner.errors import require
from planner.scenario import Sector
from planner.sweep import boustrophedon, survey_lanes
from planner.terrain import Terrain

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class SearcherParams:
    """Behaviour of the searcher model (slopes in degrees, times in seconds)."""

    time_step_s: float = 2.0
    capture_radius_m: float = 4.0
    gradient_on_slope_deg: float = 18.0
    gradient_off_slope_deg: float = 16.0
    downhill_push: float = 0.3
    stuck_time_s: float = 60.0
    tenacity_deg_per_min: float = 5.0
    slope_speed: bool = True
    max_duration_s: float = 8 * 3600.0

    def __post_init__(self) -> None:
        require(self.time_step_s > 0, "searchers.time_step_s", f"must be > 0 s, got {self.time_step_s} s")
        require(self.capture_radius_m > 0, "searchers.capture_radius_m", "must be > 0 m")
        require(
            self.gradient_off_slope_deg < self.gradient_on_slope_deg,
            "searchers.gradient_off_slope_deg",
            f"must be below gradient_on_slope_deg for hysteresis, got {self.gradient_off_slope_deg} deg "
            f">= {self.gradient_on_slope_deg} deg",
        )
        require(self.tenacity_deg_per_min >= 0, "searchers.tenacity_deg_per_min", "must be >= 0 deg/min")
        require(self.max_duration_s > 0, "searchers.max_duration_s", "must be > 0 s")


@dataclass(frozen=True, slots=True)
class SearcherTrack:
    """One searcher's anticipated trajectory.

    times_s: ``(n,)`` seconds since the search start; positions_enu_m: ``(n, 2)`` metres;
    waypoints_enu_m: ``(k, 2)`` the lawnmower waypoints it was given; completed: reached the exit.
    """

    searcher_id: str
    sector_id: str
    times_s: FloatArray
    positions_enu_m: FloatArray
    waypoints_enu_m: FloatArray
    completed: bool

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(np.diff(self.positions_enu_m, axis=0), axis=1).sum())


def sector_waypoints(sector: Sector) -> list[FloatArray]:
    """Per searcher, ``(k, 2)`` waypoints: entry, its interleaved lanes, exit."""
    n = sector.searcher_count
    lanes = survey_lanes(sector.polygon_enu_m, n * sector.lanes_per_searcher, toward_enu_m=sector.entry_enu_m)
    routes = []
    for k in range(n):
        mine = lanes[k::n]
        sweep = boustrophedon(mine, sector.entry_enu_m)
        routes.append(np.vstack([sector.entry_enu_m, sweep, sector.exit_enu_m]))
    return routes


def simulate_searchers(terrain: Terrain, sectors: tuple[Sector, ...], params: SearcherParams) -> list[SearcherTrack]:
    """Simulate every searcher of every sector together (vectorised over searchers)."""
    routes, ids, speeds = [], [], []
    for sector in sectors:
        for k, route in enumerate(sector_waypoints(sector)):
            routes.append(route)
            ids.append((f"{sector.sector_id}-{k + 1}", sector.sector_id))
            speeds.append(sector.searcher_speed_m_s)
    if not routes:
        return []
    state = _SearcherState.start(routes, np.asarray(speeds), params)
    history = [state.pos.copy()]
    while not state.done.all() and state.t_s < params.max_duration_s:
        state.step(terrain)
        history.append(state.pos.copy())
    return _tracks(np.asarray(history), state, routes, ids, params.time_step_s)


SECTOR_ORDERS = ("as_planned", "reversed")


@dataclass(frozen=True, slots=True)
class SearcherDeviation:
    """How searchers depart from their anticipated tracks (for an evaluation only; the planner never sees it).

    start_delay_s: every searcher sets off this much later; speed_factor: walking speed times this;
    sector_order: ``"as_planned"`` (entry to exit) or ``"reversed"`` (each team walks its sector from the exit
    to the entry: its lanes in the opposite order)."""

    start_delay_s: float = 0.0
    speed_factor: float = 1.0
    sector_order: str = "as_planned"

    def __post_init__(self) -> None:
        require(self.start_delay_s >= 0, "start_delay_s", f"must be >= 0 s, got {self.start_delay_s} s")
        require(self.speed_factor > 0, "speed_factor", f"must be > 0, got {self.speed_factor}")
        require(self.sector_order in SECTOR_ORDERS, "sector_order", f"must be one of {list(SECTOR_ORDERS)}")


def deviated_sectors(sectors: tuple[Sector, ...], deviation: SearcherDeviation) -> tuple[Sector, ...]:
    """The sectors as the deviating teams walk them (speed scaled, entry and exit swapped if reversed)."""
    out = []
    for s in sectors:
        s = replace(s, searcher_speed_m_s=s.searcher_speed_m_s * deviation.speed_factor)
        if deviation.sector_order == "reversed":
            s = replace(s, entry_enu_m=s.exit_enu_m, exit_enu_m=s.entry_enu_m)
        out.append(s)
    return tuple(out)


def deviated_searchers(
    terrain: Terrain, sectors: tuple[Sector, ...], params: SearcherParams, deviation: SearcherDeviation
) -> list[SearcherTrack]:
    """Simulate the searchers as they deviate: :func:`simulate_searchers` on :func:`deviated_sectors`, every
    track's times shifted by the start delay."""
    tracks = simulate_searchers(terrain, deviated_sectors(sectors, deviation), params)
    return [replace(t, times_s=t.times_s + deviation.start_delay_s) for t in tracks]


def _tracks(
    history: FloatArray, state: _SearcherState, routes: list[FloatArray], ids: list[tuple[str, str]], dt: float
) -> list[SearcherTrack]:
    tracks = []
    for s, (searcher_id, sector_id) in enumerate(ids):
        n = int(state.done_step[s]) + 1 if state.done[s] else len(history)
        pos = history[:n, s].copy()
        times = np.arange(n, dtype=np.float64) * dt
        tracks.append(SearcherTrack(searcher_id, sector_id, times, pos, routes[s], bool(state.done[s])))
    return tracks


class _SearcherState:
    """Mutable per-step state of all searchers, ``S`` of them."""

    def __init__(self, waypoints: FloatArray, n_wp: NDArray[np.int64], speed: FloatArray, p: SearcherParams):
        s = len(n_wp)
        self.p = p
        self.waypoints = waypoints
        self.n_wp = n_wp
        self.speed = speed
        self.pos = waypoints[:, 0].copy()
        self.wp = np.ones(s, dtype=np.int64)
        self.gradient_mode = np.zeros(s, dtype=bool)
        self.extra_deg = np.zeros(s)
        self.best_m = np.full(s, np.inf)
        self.stuck_s = np.zeros(s)
        self.done = self.wp >= n_wp
        self.done_step = np.zeros(s, dtype=np.int64)
        self.t_s = 0.0
        self.step_index = 0

    @classmethod
    def start(cls, routes: list[FloatArray], speed: FloatArray, p: SearcherParams) -> _SearcherState:
        k_max = max(len(r) for r in routes)
        wps = np.stack([np.vstack([r, np.repeat(r[-1:], k_max - len(r), axis=0)]) for r in routes])
        return cls(wps, np.array([len(r) for r in routes], dtype=np.int64), speed, p)

    def step(self, terrain: Terrain) -> None:
        p = self.p
        self._advance_reached()
        rows = np.arange(len(self.pos))
        target = self.waypoints[rows, np.minimum(self.wp, self.n_wp - 1)]
        to_target = target - self.pos
        dist = _norms(to_target)
        heading = to_target / np.maximum(dist, 1e-9)[:, None]
        grad = terrain.gradient_at(self.pos)
        slope_deg = np.degrees(np.arctan(_norms(grad)))
        self._update_mode(slope_deg)
        if self.gradient_mode.any():
            heading = np.where(self.gradient_mode[:, None], _skirt(heading, grad, p.downhill_push), heading)
        speed = self.speed * (_tobler_factor(heading, grad) if p.slope_speed else 1.0)
        step_m = np.minimum(speed * p.time_step_s, dist)
        x_min, x_max, y_min, y_max = terrain.grid.extent_m
        moved = np.clip(self.pos + heading * step_m[:, None], (x_min, y_min), (x_max, y_max))
        self.pos = np.where(self.done[:, None], self.pos, moved)
        self._update_tenacity(dist)
        self.t_s += p.time_step_s
        self.step_index += 1

    def _advance_reached(self) -> None:
        rows = np.arange(len(self.pos))
        while True:
            target = self.waypoints[rows, np.minimum(self.wp, self.n_wp - 1)]
            # Intermediate waypoints count within the capture radius; the exit must be walked onto.
            radius = np.where(self.wp >= self.n_wp - 1, 1e-6, self.p.capture_radius_m)
            reached = ~self.done & (_norms(target - self.pos) <= radius)
            if not reached.any():
                return
            self.wp[reached] += 1
            self.best_m[reached] = np.inf
            self.stuck_s[reached] = 0.0
            self.extra_deg[reached] = 0.0
            finished = reached & (self.wp >= self.n_wp)
            self.done_step[finished] = self.step_index
            self.done |= finished

    def _update_mode(self, slope_deg: FloatArray) -> None:
        p = self.p
        on = slope_deg > p.gradient_on_slope_deg + self.extra_deg
        off = slope_deg < p.gradient_off_slope_deg + self.extra_deg
        self.gradient_mode = (self.gradient_mode | on) & ~off

    def _update_tenacity(self, dist_m: FloatArray) -> None:
        p = self.p
        progressed = dist_m < self.best_m - 0.5
        self.best_m = np.where(progressed, dist_m, self.best_m)
        self.stuck_s = np.where(progressed, 0.0, self.stuck_s + p.time_step_s)
        stuck = self.stuck_s > p.stuck_time_s
        self.extra_deg = self.extra_deg + stuck * p.tenacity_deg_per_min * p.time_step_s / 60.0


def _norms(xy: FloatArray) -> FloatArray:
    """Length of each row of ``(m, 2)`` (as ``np.linalg.norm(xy, axis=1)``, in fewer steps)."""
    return np.asarray(np.sqrt(xy[:, 0] * xy[:, 0] + xy[:, 1] * xy[:, 1]))


def _skirt(heading: FloatArray, grad: FloatArray, downhill_push: float) -> FloatArray:
    """Heading on ground too steep to climb; unit vectors.

    Where the waypoint lies uphill, walk along the contour on the side the waypoint is on, drifting slightly
    downhill; where it lies level or downhill, keep heading for it.
    """
    g_norm = np.linalg.norm(grad, axis=1, keepdims=True)
    up = grad / np.maximum(g_norm, 1e-12)
    contour = np.stack([-up[:, 1], up[:, 0]], axis=1)
    side = np.where(np.sum(heading * contour, axis=1, keepdims=True) < 0, -1.0, 1.0)
    skirt = side * contour - downhill_push * up
    skirt /= np.maximum(np.linalg.norm(skirt, axis=1, keepdims=True), 1e-12)
    climbing = np.sum(heading * up, axis=1, keepdims=True) > 0
    return np.where(climbing, skirt, heading)


def _tobler_factor(heading: FloatArray, grad: FloatArray) -> FloatArray:
    """Tobler's hiking function ``exp(-3.5 |dz/dx + 0.05|)`` relative to its flat-ground value.

    Floored at ``_MIN_SPEED_FACTOR``: on ground steep enough to stop a walker, people scramble.
    """
    dz_dx = np.sum(heading * grad, axis=1)
    factor = np.exp(-3.5 * np.abs(dz_dx + 0.05)) / np.exp(-3.5 * 0.05)
    return np.asarray(np.maximum(factor, _MIN_SPEED_FACTOR))


_MIN_SPEED_FACTOR = 0.25


def tracks_from(tracks: tuple[SearcherTrack, ...], from_s: float) -> tuple[SearcherTrack, ...]:
    """The anticipated searcher tracks (times since the search start) from ``from_s`` since the search start
    on, their times since then: what the searchers will still cover when a plan starts ``from_s`` late."""
    if from_s <= 0:
        return tracks
    out = []
    for t in tracks:
        keep = t.times_s >= from_s
        if int(keep.sum()) < 2:
            continue
        out.append(replace(t, times_s=t.times_s[keep] - from_s, positions_enu_m=t.positions_enu_m[keep]))
    return tuple(out)
