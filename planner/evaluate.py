"""Search-effectiveness evaluator, independent of the planner's GP.

Simulated people are swept, in time, by every searcher and UAV at their own speed:

* a UAV sees a disc of radius ``h tan(fov / 2)`` under it (the inscribed circle of a square footprint);
  a person who comes into view is detected with probability ``p_max * 2^-(h / h_half)^2``, once per
  pass (consecutive frames of one pass are not independent looks);
* a searcher sees ``searcher_radius_m`` around them and detects with ``searcher_p`` per pass;
* sensors sweep segments between time steps (nothing is skipped between frames); a UAV stops looking
  when it lands, a searcher when they reach the sector exit.

Two populations give the two headline numbers:

* ``found_pct``: moving people from a lost-person model other than the one planned with, tracked over the
  search; ``mean_time_to_find_s`` is the mean over those found, ``expected_time_to_find_s`` the censored
  mean ``E[min(T_find, T)] = integral of (1 - found(t)) dt``;
* ``pos``: the probability of success in the search-theory sense, for a stationary person distributed as
  the planning heatmap (including the mass outside the area, which no one can find).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.errors import require
from planner.lost_person import Heatmap, WalkerTracks
from planner.plan import TimedTrack
from planner.searcher import SearcherTrack

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class DetectionParams:
    """The evaluator's detection model (kept apart from the planner's sensor model)."""

    camera_fov_deg: float = 60.0
    uav_p_max: float = 0.95
    uav_half_alt_m: float = 70.0
    searcher_radius_m: float = 10.0
    searcher_p: float = 0.7
    time_step_s: float = 2.0

    def __post_init__(self) -> None:
        require(0 < self.uav_p_max <= 1, "evaluation.uav_p_max", "must be in (0, 1]")
        require(self.uav_half_alt_m > 0, "evaluation.uav_half_alt_m", "must be > 0 m")
        require(0 <= self.searcher_p <= 1, "evaluation.searcher_p", "must be in [0, 1]")
        require(self.time_step_s > 0, "evaluation.time_step_s", "must be > 0 s")

    def uav_detection_probability(self, alt_agl_m: FloatArray) -> FloatArray:
        return np.asarray(self.uav_p_max * np.exp2(-((np.asarray(alt_agl_m) / self.uav_half_alt_m) ** 2)))


@dataclass(frozen=True, slots=True)
class Evaluation:
    """Search effectiveness of one plan. Times are seconds since the search start."""

    found_pct: float
    found_by_uav_pct: float
    mean_time_to_find_s: float
    expected_time_to_find_s: float
    pos: float
    times_s: FloatArray
    found_fraction: FloatArray
    pos_over_time: FloatArray


@dataclass(frozen=True, slots=True)
class _Sensors:
    """Every sensor's state on the time grid: ``xy (S, T, 2)``, ``radius_m (S, T)``, ``p_detect (S, T)``,
    ``active (S, T)`` and ``is_uav (S,)``."""

    xy: FloatArray
    radius_m: FloatArray
    p_detect: FloatArray
    active: NDArray[np.bool_]
    is_uav: NDArray[np.bool_]


def _on_grid(track: TimedTrack, times: FloatArray) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    ts = track.times_s
    xy = np.column_stack(
        [np.interp(times, ts, track.positions_enu_m[:, 0]), np.interp(times, ts, track.positions_enu_m[:, 1])]
    )
    return xy, np.interp(times, ts, track.alt_agl_m), (times >= ts[0]) & (times <= ts[-1])


def _sensors(uavs: list[TimedTrack], searchers: list[TimedTrack], times: FloatArray, p: DetectionParams) -> _Sensors:
    xy, radius, prob, active, is_uav = [], [], [], [], []
    half_tan = np.tan(np.radians(p.camera_fov_deg) / 2.0)
    for track, uav in [(t, True) for t in uavs] + [(t, False) for t in searchers]:
        pos, h, on = _on_grid(track, times)
        h = np.maximum(h, 0.0)
        xy.append(pos)
        radius.append(h * half_tan if uav else np.full(len(times), p.searcher_radius_m))
        prob.append(p.uav_detection_probability(h) if uav else np.full(len(times), p.searcher_p))
        active.append(on)
        is_uav.append(uav)
    n_t = len(times)
    return _Sensors(
        np.asarray(xy).reshape(-1, n_t, 2),
        np.asarray(radius).reshape(-1, n_t),
        np.asarray(prob).reshape(-1, n_t),
        np.asarray(active, dtype=bool).reshape(-1, n_t),
        np.asarray(is_uav, dtype=bool),
    )


def _segment_distances(people: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """``(S, n)`` distance of each person to each sensor's swept segment ``a[s] -> b[s]``."""
    ab = b - a  # (S, 2)
    denom = np.maximum(np.sum(ab * ab, axis=1), 1e-12)[:, None]
    rel = people[None, :, :] - a[:, None, :]
    t = np.clip(np.einsum("snd,sd->sn", rel, ab) / denom, 0.0, 1.0)
    return np.asarray(np.linalg.norm(rel - t[..., None] * ab[:, None, :], axis=2))


def sweep(
    sensors: _Sensors,
    positions_at: Callable[[float], FloatArray],
    n_people: int,
    times: FloatArray,
    rng: np.random.Generator,
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """First detection time of each person (inf if never) and whether a UAV made it."""
    found_s = np.full(n_people, np.inf)
    by_uav = np.zeros(n_people, dtype=bool)
    n_s = len(sensors.is_uav)
    was_in = np.zeros((n_s, n_people), dtype=bool)
    if n_s == 0:
        return found_s, by_uav
    for k in range(1, len(times)):
        people = positions_at(float(times[k]))
        on = sensors.active[:, k] | sensors.active[:, k - 1]
        radius = np.maximum(sensors.radius_m[:, k], sensors.radius_m[:, k - 1])
        inside = (_segment_distances(people, sensors.xy[:, k - 1], sensors.xy[:, k]) <= radius[:, None]) & on[:, None]
        new_pass = inside & ~was_in & ~np.isfinite(found_s)[None, :]
        hit = new_pass & (rng.random((n_s, n_people)) < sensors.p_detect[:, k][:, None])
        first = hit.any(axis=0)
        found_s[first] = times[k]
        by_uav[first] = (hit[:, first] & sensors.is_uav[:, None]).any(axis=0)
        was_in = inside
    return found_s, by_uav


def evaluate(
    uav_tracks: list[TimedTrack],
    searcher_tracks: list[TimedTrack],
    people: WalkerTracks,
    planning_heatmap: Heatmap,
    search_start_s: float,
    duration_s: float,
    params: DetectionParams,
    rng: np.random.Generator,
    n_static: int = 5000,
) -> Evaluation:
    """Sweep ``people`` (moving, times since the LKP) and a stationary population from the heatmap."""
    times = np.arange(0.0, duration_s + 1e-9, params.time_step_s)
    sensors = _sensors(uav_tracks, searcher_tracks, times, params)
    found_s, by_uav = sweep(sensors, lambda t: people.positions_at(search_start_s + t), people.n_walkers, times, rng)
    static = _static_people(planning_heatmap, n_static, rng)
    static_found, _ = sweep(sensors, lambda t: static, n_static, times, rng)
    inside = planning_heatmap.inside_mass
    found_frac = np.array([(found_s <= t).mean() for t in times])
    pos_t = np.array([(static_found <= t).mean() for t in times]) * inside
    hits = np.isfinite(found_s)
    return Evaluation(
        found_pct=100.0 * float(hits.mean()),
        found_by_uav_pct=100.0 * float((hits & by_uav).mean()),
        mean_time_to_find_s=float(found_s[hits].mean()) if hits.any() else float("nan"),
        expected_time_to_find_s=float(np.trapezoid(1.0 - found_frac, times)),
        pos=float(pos_t[-1]),
        times_s=times,
        found_fraction=found_frac,
        pos_over_time=pos_t,
    )


def _static_people(heatmap: Heatmap, n: int, rng: np.random.Generator) -> FloatArray:
    """``n`` points drawn from the heatmap: a cell by its probability, then uniformly inside it."""
    g = heatmap.grid
    cells = rng.choice(g.n_cells, size=n, p=heatmap.probability.ravel() / heatmap.probability.sum())
    iy, ix = np.divmod(cells, g.n_x)
    jitter = rng.uniform(0.0, 1.0, (n, 2))
    return np.column_stack(
        [g.x0_m + (ix + jitter[:, 0]) * g.resolution_m, g.y0_m + (iy + jitter[:, 1]) * g.resolution_m]
    )


def searcher_timed_track(track: SearcherTrack) -> TimedTrack:
    """A searcher's track as a sensor track on the ground."""
    return TimedTrack(track.times_s, track.positions_enu_m, np.zeros(len(track.times_s)))
