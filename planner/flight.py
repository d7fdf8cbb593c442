"""How an aircraft flies a path: the wind, its limits, and the time from launch to recovery.

A sortie is: a vertical climb at the launch point to the path's first height (at ``max_climb_m_s``), the path,
and a vertical descent at the recovery point (at ``max_descent_m_s``). Along the path the aircraft holds its
airspeed ``a`` through a constant wind ``w``; its ground speed along a horizontal heading at angle ``theta``
to the wind's downwind direction is

    g(theta) = w cos(theta) + sqrt(a^2 - w^2 sin^2(theta))        (no progress where a^2 < w^2 sin^2(theta))

A multirotor (``min_turn_radius_m == 0``) slows down where the terrain-following height changes faster than it
may climb or descend, as PX4 and ArduPilot do on a 3-D leg: each piece of path takes
``max(ds / g, dz_up / max_climb_m_s, dz_down / max_descent_m_s)``. A fixed-wing aircraft cannot slow below its
airspeed, so its required climb and descent rates are checked instead (:func:`required_rates_m_s`).

Budgets: ``1 / g = (sqrt(a^2 - w^2 sin^2 theta) - w cos theta) / (a^2 - w^2)``, so any path of horizontal length
``L`` whose end lies ``D`` metres downwind of its start takes at most ``(a L - w D) / (a^2 - w^2)`` seconds of
level flight. :func:`path_length_budget_m` inverts that bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.errors import InfeasibleRequestError, require

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class Wind:
    """A constant wind: ``speed_m_s`` blowing *from* ``from_deg`` (degrees clockwise from north, as reported)."""

    speed_m_s: float = 0.0
    from_deg: float = 0.0

    def __post_init__(self) -> None:
        require(
            math.isfinite(self.speed_m_s) and self.speed_m_s >= 0,
            "wind_speed_m_s",
            f"must be >= 0 m/s, got {self.speed_m_s}",
        )
        require(math.isfinite(self.from_deg), "wind_from_deg", f"must be a finite bearing, got {self.from_deg}")

    @property
    def velocity_enu_m_s(self) -> FloatArray:
        """The air's velocity over the ground, ``[east, north]`` m/s (it blows towards ``from_deg + 180``)."""
        to = math.radians(self.from_deg + 180.0)
        return np.array([self.speed_m_s * math.sin(to), self.speed_m_s * math.cos(to)])


@dataclass(frozen=True, slots=True)
class VehicleLimits:
    """What an airframe can do: ``min_turn_radius_m`` (0 for a multirotor, which can stop and turn), vertical
    rates, and the separation it keeps from the other UAVs of its team: ``min_separation_m`` horizontally, or
    ``min_vertical_separation_m`` in height when closer."""

    min_turn_radius_m: float = 0.0
    max_climb_m_s: float = 3.0
    max_descent_m_s: float = 2.0
    min_separation_m: float = 30.0
    min_vertical_separation_m: float = 15.0

    def __post_init__(self) -> None:
        for name in ("max_climb_m_s", "max_descent_m_s"):
            value = getattr(self, name)
            require(math.isfinite(value) and value > 0, name, f"must be > 0 m/s, got {value}")
        for name in ("min_turn_radius_m", "min_separation_m", "min_vertical_separation_m"):
            value = getattr(self, name)
            require(math.isfinite(value) and value >= 0, name, f"must be >= 0 m, got {value}")

    @property
    def can_slow_down(self) -> bool:
        return self.min_turn_radius_m == 0.0


def ground_speeds_m_s(headings_xy: FloatArray, airspeed_m_s: float, wind: Wind) -> FloatArray:
    """Ground speed along each ``(n, 2)`` unit heading; 0 where the wind allows no progress along it."""
    w = wind.velocity_enu_m_s
    along = np.asarray(headings_xy, dtype=np.float64) @ w
    across_sq = np.maximum(float(w @ w) - along**2, 0.0)
    disc = airspeed_m_s**2 - across_sq
    g = along + np.sqrt(np.maximum(disc, 0.0))
    return np.where((disc > 0) & (g > 1e-9), g, 0.0)


@dataclass(frozen=True, slots=True)
class SortieTiming:
    """Times of a sortie: ``times_s (n,)`` at each path point since launch (the takeoff climb first),
    ``takeoff_s``, ``path_s``, ``landing_s`` and their sum ``sortie_s``; ``stalled_at`` is the index of the
    first path point the aircraft cannot fly on from in this wind (None if it can fly it all)."""

    times_s: FloatArray
    takeoff_s: float
    path_s: float
    landing_s: float
    stalled_at: int | None

    @property
    def sortie_s(self) -> float:
        return self.takeoff_s + self.path_s + self.landing_s


def sortie_timing(
    points_amsl_m: FloatArray,
    alt_start_agl_m: float,
    alt_end_agl_m: float,
    airspeed_m_s: float,
    wind: Wind,
    limits: VehicleLimits,
) -> SortieTiming:
    """Time along ``(n, 3)`` ``[x, y, z_amsl]`` path points, with the takeoff to ``alt_start_agl_m`` and the
    landing from ``alt_end_agl_m`` (see the module docstring for the model)."""
    p = np.asarray(points_amsl_m, dtype=np.float64)
    step = np.diff(p, axis=0)
    ds = np.linalg.norm(step[:, :2], axis=1)
    heading = np.divide(step[:, :2], ds[:, None], out=np.zeros_like(step[:, :2]), where=ds[:, None] > 1e-12)
    g = ground_speeds_m_s(heading, airspeed_m_s, wind)
    moving = ds > 1e-12
    stalled = np.flatnonzero(moving & (g <= 0))
    level = np.divide(ds, g, out=np.zeros_like(ds), where=g > 0)
    if limits.can_slow_down:
        dz = step[:, 2]
        vertical = np.maximum(dz, 0.0) / limits.max_climb_m_s + np.maximum(-dz, 0.0) / limits.max_descent_m_s
        level = np.maximum(level, vertical)
    takeoff_s = max(alt_start_agl_m, 0.0) / limits.max_climb_m_s
    landing_s = max(alt_end_agl_m, 0.0) / limits.max_descent_m_s
    if len(stalled):
        level[stalled[0] :] = np.inf
    times = takeoff_s + np.concatenate([[0.0], np.cumsum(level)])
    return SortieTiming(
        times, takeoff_s, float(times[-1] - takeoff_s), landing_s, int(stalled[0]) if len(stalled) else None
    )


def required_rates_m_s(points_amsl_m: FloatArray, times_s: FloatArray) -> tuple[float, float]:
    """The fastest climb and descent (both >= 0) along timed ``(n, 3)`` points."""
    dz = np.diff(np.asarray(points_amsl_m, dtype=np.float64)[:, 2])
    dt = np.diff(times_s)
    ok = dt > 1e-9
    rate = np.zeros_like(dz)
    rate[ok] = dz[ok] / dt[ok]
    return float(max(rate.max(initial=0.0), 0.0)), float(max(-rate.min(initial=0.0), 0.0))


def path_length_budget_m(
    air_time_s: float,
    airspeed_m_s: float,
    wind: Wind,
    start_enu_m: FloatArray,
    end_enu_m: FloatArray,
    uav_id: str = "",
) -> float:
    """The horizontal path length that level flight from ``start_enu_m`` to ``end_enu_m`` can always fly in
    ``air_time_s`` in this wind, whatever the path's shape (the module's bound)."""
    a, w = airspeed_m_s, wind.speed_m_s
    if w >= a:
        raise InfeasibleRequestError(
            "wind_speed_m_s",
            f"UAV {uav_id!r} cannot fly in a {w:g} m/s wind: its airspeed is {a:g} m/s",
        )
    downwind = wind.velocity_enu_m_s / w if w > 0 else np.zeros(2)
    d = float((np.asarray(end_enu_m) - np.asarray(start_enu_m)) @ downwind)
    return max(((a * a - w * w) * air_time_s + w * d) / a, 0.0)


def min_turn_radii_m(control_points: FloatArray, per_segment: int = 64) -> FloatArray:
    """Horizontal radius of curvature of a cubic Bezier chain at ``per_segment`` points of each segment
    (inf on straight pieces, 0 at a cusp where the curve stops)."""
    cp = np.asarray(control_points, dtype=np.float64)[:, :2]
    n_seg = (len(cp) - 1) // 3
    t = np.linspace(0.0, 1.0, per_segment)[:, None]
    out = []
    for k in range(n_seg):
        p0, p1, p2, p3 = cp[3 * k : 3 * k + 4]
        d1 = 3.0 * ((1 - t) ** 2 * (p1 - p0) + 2 * (1 - t) * t * (p2 - p1) + t**2 * (p3 - p2))
        d2 = 6.0 * ((1 - t) * (p2 - 2 * p1 + p0) + t * (p3 - 2 * p2 + p1))
        cross = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
        speed = np.linalg.norm(d1, axis=1)
        radius = np.divide(speed**3, cross, out=np.full(len(speed), np.inf), where=cross > 1e-12)
        out.append(np.where(speed < 1e-9, 0.0, radius))
    return np.concatenate(out) if out else np.array([np.inf])
