"""A plan's UAV paths: per vehicle, a C1 cubic Bezier chain over ``[x_enu_m, y_enu_m, alt_agl_m]``.

Heights are above the terrain (AGL): the AMSL height flown at a point is the terrain elevation there plus
the chain's third coordinate. Times along a path follow :func:`planner.flight.sortie_timing` (airspeed, wind,
vertical limits, the takeoff climb) from the vehicle's launch, ``launch_delay_s`` after the search start.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from planner import bezier
from planner.errors import require
from planner.flight import SortieTiming, VehicleLimits, Wind, sortie_timing
from planner.safety import PathCheck, flown_length_m
from planner.terrain import Terrain

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class TimedTrack:
    """Positions over time: ``times_s (n,)`` since the search start, ``positions_enu_m (n, 2)``, and
    ``alt_agl_m (n,)`` (zeros for people on the ground)."""

    times_s: FloatArray
    positions_enu_m: FloatArray
    alt_agl_m: FloatArray

    def until(self, t_s: float) -> TimedTrack | None:
        """The part covered by ``t_s`` (its vertices at or before it); ``None`` when fewer than two."""
        keep = self.times_s <= t_s
        if int(keep.sum()) < 2:
            return None
        return TimedTrack(self.times_s[keep], self.positions_enu_m[keep], self.alt_agl_m[keep])


@dataclass(frozen=True, slots=True)
class UavPath:
    """One vehicle's planned path.

    control_points_m: ``(3 * n_seg + 1, 3)`` Bezier control polygon, columns ``[x_enu_m, y_enu_m, alt_agl_m]``.
    speed_m_s: cruise airspeed along the path; launch_delay_s: launch after the search start; wind and limits:
    what its times follow.
    """

    uav_id: str
    control_points_m: FloatArray
    speed_m_s: float
    launch_delay_s: float = 0.0
    wind: Wind = field(default_factory=Wind)
    limits: VehicleLimits = field(default_factory=VehicleLimits)

    def __post_init__(self) -> None:
        cp = np.asarray(self.control_points_m, dtype=np.float64)
        require(cp.ndim == 2 and cp.shape[1] == 3, "control_points_m", f"must be (n, 3), got {cp.shape}")
        bezier.n_segments(cp)
        require(bool(np.all(np.isfinite(cp))), "control_points_m", f"UAV {self.uav_id!r} path has NaN or inf")
        require(self.speed_m_s > 0, "speed_m_s", f"must be > 0 m/s, got {self.speed_m_s} m/s")
        cp.setflags(write=False)
        object.__setattr__(self, "control_points_m", cp)

    def sample(self, spacing_m: float) -> FloatArray:
        """``(m, 3)`` points about every ``spacing_m`` of horizontal arc length, end points included."""
        points, _ = bezier.sample_by_length(self.control_points_m, spacing_m, columns=2)
        return points

    def flown_polyline_amsl_m(self, terrain: Terrain, spacing_m: float = 2.0) -> FloatArray:
        """``(m, 3)`` dense ``[x, y, z_amsl]`` samples of the path as flown over ``terrain``."""
        p = self.sample(spacing_m)
        return np.column_stack([p[:, :2], terrain.elevation_at(p[:, :2]) + p[:, 2]])

    def length_m(self, terrain: Terrain) -> float:
        """Length of the path as flown (3-D, AMSL heights), metres (:func:`planner.safety.flown_length_m`)."""
        return flown_length_m(self.control_points_m, terrain)

    def timing(self, terrain: Terrain, spacing_m: float = 2.0) -> tuple[FloatArray, SortieTiming]:
        """The flown ``[x, y, z_amsl]`` samples and their sortie timing (times since launch)."""
        p = self.flown_polyline_amsl_m(terrain, spacing_m)
        cp = self.control_points_m
        return p, sortie_timing(p, float(cp[0, 2]), float(cp[-1, 2]), self.speed_m_s, self.wind, self.limits)

    def timed_track(self, terrain: Terrain, spacing_m: float = 2.0) -> TimedTrack:
        """Positions over time since the search start along the flown path (takeoff and landing excluded:
        the camera searches from the path)."""
        p = self.sample(spacing_m)
        _, timing = self.timing(terrain, spacing_m)
        return TimedTrack(self.launch_delay_s + timing.times_s, p[:, :2].copy(), p[:, 2].copy())


@dataclass(frozen=True)
class PlanResult:
    """A planned (or baseline) set of UAV paths with its risk and how it was made.

    method: ``no_uav``, ``manual``, ``rrt_star``, ``risk``, ``lawnmower`` or a classic pattern
    (``parallel_track``, ``expanding_square``, ``sector_search``; :mod:`planner.patterns`); risk and
    risk_no_uav use the same risk model; checks: the exact safety checks of every path (all passed).
    ``risk`` is computed from ``risk_of`` when first read (a GP posterior: the candidates a planner scores
    by another objective and drops never pay for it).
    """

    method: str
    uav_paths: tuple[UavPath, ...]
    risk_of: Callable[[], float] = field(repr=False, compare=False)
    risk_no_uav: float
    planning_time_s: float
    stopped_early: bool = False
    iterations: int = 0
    checks: tuple[PathCheck, ...] = ()

    @cached_property
    def risk(self) -> float:
        return self.risk_of()

    @property
    def risk_pct_of_no_uav(self) -> float:
        return 100.0 * self.risk / self.risk_no_uav if self.risk_no_uav > 0 else 100.0
