"""Keeping the team apart: every two airborne UAVs at least ``min_separation_m`` apart horizontally at the same
time, or ``min_vertical_separation_m`` apart in height (the larger of the two vehicles' figures), from takeoff at
the launch point to touchdown at the recovery point.

The team launches together where it can; where two sorties would meet (always so from one staging point), the
later one's launch moves on by ``launch_interval_s`` until they do not (:func:`stagger_launches`). Positions are
compared every 0.25 s, each separation widened by what the pair can close between two samples (half the step
times the sum of their fastest speeds), so no approach between samples goes unseen.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.errors import NoFeasiblePathError
from planner.flight import VehicleLimits

FloatArray = NDArray[np.float64]
_STEP_S = 0.25
MAX_STAGGER_STEPS = 40


@dataclass(frozen=True, slots=True)
class FlightTrack:
    """One sortie in the air: ``times_s (n,)`` since launch, from the takeoff (at the launch point, on the
    ground) to the touchdown, ``points_amsl_m (n, 3)``, and its fastest horizontal and vertical speeds."""

    uav_id: str
    times_s: FloatArray
    points_amsl_m: FloatArray
    limits: VehicleLimits
    max_speed_m_s: float
    max_vertical_speed_m_s: float


def flight_track(
    uav_id: str,
    path_amsl_m: FloatArray,
    path_times_s: FloatArray,
    landing_s: float,
    ground_amsl_m: tuple[float, float],
    limits: VehicleLimits,
) -> FlightTrack:
    """The sortie as flown: up from the launch point's ground, the timed path, down to the recovery point's."""
    p = np.asarray(path_amsl_m, dtype=np.float64)
    start = np.array([p[0, 0], p[0, 1], ground_amsl_m[0]])
    end = np.array([p[-1, 0], p[-1, 1], ground_amsl_m[1]])
    times = np.concatenate([[0.0], path_times_s, [path_times_s[-1] + landing_s]])
    points = np.vstack([start, p, end])
    return FlightTrack(uav_id, times, points, limits, _max_speed(times, points), _max_speed(times, points, True))


@dataclass(frozen=True, slots=True)
class Conflict:
    first: str
    second: str
    time_s: float
    horizontal_m: float
    vertical_m: float

    def describe(self) -> str:
        return (
            f"{self.first} and {self.second} come within {self.horizontal_m:.0f} m horizontally and "
            f"{self.vertical_m:.0f} m vertically {self.time_s:.0f} s after the first launch"
        )


def _positions(track: FlightTrack, t: FloatArray) -> FloatArray:
    return np.column_stack([np.interp(t, track.times_s, track.points_amsl_m[:, k]) for k in range(3)])


def _max_speed(times_s: FloatArray, points_amsl_m: FloatArray, vertical: bool = False) -> float:
    """Fastest horizontal (or vertical) speed between consecutive samples."""
    dt = np.diff(times_s)
    step = np.diff(points_amsl_m, axis=0)
    dist = np.abs(step[:, 2]) if vertical else np.linalg.norm(step[:, :2], axis=1)
    ok = dt > 1e-9
    return float((dist[ok] / dt[ok]).max(initial=0.0))


def first_conflict(a: FlightTrack, b: FlightTrack, delay_a_s: float, delay_b_s: float) -> Conflict | None:
    """The first time ``a`` and ``b`` (launched ``delay_*_s`` after the first launch) are too close, if any."""
    lo = max(delay_a_s, delay_b_s)
    hi = min(delay_a_s + a.times_s[-1], delay_b_s + b.times_s[-1])
    if hi < lo:
        return None
    t = np.append(np.arange(lo, hi, _STEP_S), hi)
    pa, pb = _positions(a, t - delay_a_s), _positions(b, t - delay_b_s)
    horizontal = np.linalg.norm(pa[:, :2] - pb[:, :2], axis=1)
    vertical = np.abs(pa[:, 2] - pb[:, 2])
    # between two samples the pair closes by at most (speed_a + speed_b) * step: demand that much more at samples
    slack_h = 0.5 * _STEP_S * (a.max_speed_m_s + b.max_speed_m_s)
    slack_v = 0.5 * _STEP_S * (a.max_vertical_speed_m_s + b.max_vertical_speed_m_s)
    need_h = max(a.limits.min_separation_m, b.limits.min_separation_m) + slack_h
    need_v = max(a.limits.min_vertical_separation_m, b.limits.min_vertical_separation_m) + slack_v
    bad = np.flatnonzero((horizontal < need_h) & (vertical < need_v))
    if not len(bad):
        return None
    k = int(bad[0])
    return Conflict(a.uav_id, b.uav_id, float(t[k]), float(horizontal[k]), float(vertical[k]))


def conflicts(tracks: list[FlightTrack], delays_s: list[float]) -> list[Conflict]:
    """Every pair's first conflict."""
    out = []
    for i in range(len(tracks)):
        for j in range(i + 1, len(tracks)):
            c = first_conflict(tracks[i], tracks[j], delays_s[i], delays_s[j])
            if c is not None:
                out.append(c)
    return out


def stagger_launches(tracks: list[FlightTrack], interval_s: float) -> list[float]:
    """Launch delays (the first at 0): each UAV's starts at 0 and moves on by ``interval_s`` while it would
    meet one earlier in the team. Raises when no delay within ``MAX_STAGGER_STEPS`` intervals works."""
    delays: list[float] = []
    for j, track in enumerate(tracks):
        delay = 0.0
        clash: Conflict | None = None
        for _ in range(MAX_STAGGER_STEPS):
            clash = next((c for i in range(j) if (c := first_conflict(tracks[i], track, delays[i], delay))), None)
            if clash is None:
                break
            delay += interval_s
        else:
            why = clash.describe() if clash else "conflicts at every launch time tried"
            raise NoFeasiblePathError(f"no launch time keeps the team apart: {why}")
        delays.append(delay)
    return delays
