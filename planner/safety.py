"""Flight rules and their exact checks on final paths: no-fly cylinders, area, altitude, length and air-time
budgets (launch to recovery, in the wind), turn radius and climb/descent rates.

Exactness: a cubic segment's derivative is bounded by ``3 max |P_{i+1} - P_i|`` (convex hull of the
derivative's control points), so sampling it at ``n >= 3 max |dP| / h_step`` equal parameter steps leaves
no point of the curve farther than ``h_step / 2`` from a sample. A path whose samples all keep
``h_step / 2`` of clearance therefore never enters a no-fly cylinder. Altitudes are exact by the convex
hull property: control-point altitudes inside ``[h_min, h_max]`` keep the whole curve inside. The area edge is
checked the same way: samples ``h_step / 2`` inside it keep the curve inside.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from planner import bezier
from planner.flight import SortieTiming, Wind, min_turn_radii_m, required_rates_m_s, sortie_timing
from planner.scenario import Scenario, UavSpec
from planner.terrain import Terrain

FloatArray = NDArray[np.float64]
_STEP_M = 1.0


@dataclass(frozen=True, slots=True)
class FlightRules:
    """Where UAVs may be: inside ``extent_m`` (x_min, x_max, y_min, y_max), outside the no-fly cylinders
    (``centres_m (k, 2)``, ``radii_m (k,)``), between ``alt_min_agl_m`` and ``alt_max_agl_m``.
    ``margin_m`` is the buffer planners keep from the cylinders and the area edge."""

    extent_m: tuple[float, float, float, float]
    centres_m: FloatArray
    radii_m: FloatArray
    alt_min_agl_m: float
    alt_max_agl_m: float
    margin_m: float = 5.0

    @classmethod
    def from_scenario(cls, scenario: Scenario, margin_m: float = 5.0) -> FlightRules:
        zones = scenario.no_fly_zones
        centres = np.array([z.centre_enu_m for z in zones]).reshape(-1, 2)
        radii = np.array([z.radius_m for z in zones], dtype=np.float64)
        team = scenario.uav_team
        return cls(scenario.grid.extent_m, centres, radii, team.alt_min_agl_m, team.alt_max_agl_m, margin_m)

    def nfz_clearance_m(self, xy: FloatArray) -> FloatArray:
        """Distance from each ``(m, 2+)`` point to the nearest cylinder wall (negative inside); inf if none."""
        p = np.atleast_2d(xy)[:, :2]
        if len(self.radii_m) == 0:
            return np.full(len(p), np.inf)
        d = np.linalg.norm(p[:, None, :] - self.centres_m[None], axis=2) - self.radii_m[None]
        return np.asarray(d.min(axis=1))

    def valid_points(self, points: FloatArray, margin_m: float | None = None) -> NDArray[np.bool_]:
        """Planning validity of ``(m, 3)`` ``[x, y, alt_agl]`` points, keeping ``margin_m`` (default the rules')."""
        m = self.margin_m if margin_m is None else margin_m
        p = np.atleast_2d(points)
        x_min, x_max, y_min, y_max = self.extent_m
        inside = (p[:, 0] >= x_min) & (p[:, 0] <= x_max) & (p[:, 1] >= y_min) & (p[:, 1] <= y_max)
        ok = inside & (self.nfz_clearance_m(p) >= m)
        if p.shape[1] > 2:
            ok &= (p[:, 2] >= self.alt_min_agl_m - 1e-9) & (p[:, 2] <= self.alt_max_agl_m + 1e-9)
        return np.asarray(ok)


@dataclass(frozen=True, slots=True)
class PathCheck:
    """Result of the exact checks on one path."""

    uav_id: str
    problems: tuple[str, ...]
    length_m: float
    min_nfz_clearance_m: float
    min_alt_agl_m: float
    max_alt_agl_m: float
    dense_points: FloatArray = field(repr=False)
    sortie_time_s: float = 0.0
    air_time_budget_s: float = float("inf")
    timing: SortieTiming | None = field(default=None, repr=False)

    @property
    def over_air_time(self) -> bool:
        """The sortie is longer than the air-time budget (and could be fixed by flying a shorter path)."""
        return self.sortie_time_s > self.air_time_budget_s + 1e-6

    @property
    def ok(self) -> bool:
        return not self.problems


def dense_samples(control_points: FloatArray, step_m: float = _STEP_M) -> FloatArray:
    """Samples no farther than ``step_m`` apart along the curve (bound from the control polygon): segment ``k``
    at ``n_k = max(2, ceil(3 max |dP_xy| / step_m) + 1)`` equal parameter steps, each joint once."""
    seg, first, t = segment_samples(control_points, step_m)
    return np.asarray(np.einsum("mi,mid->md", bezier.bernstein(t), seg[first]))


def segment_samples(control_points: FloatArray, step_m: float) -> tuple[FloatArray, NDArray[np.int64], FloatArray]:
    """``(segments (S, 4, D), segment of each sample (m,), its parameter t (m,))`` for :func:`dense_samples`."""
    seg = bezier.segments(control_points)
    bound = 3.0 * np.linalg.norm(np.diff(seg[:, :, :2], axis=1), axis=2).max(axis=1)
    n = np.maximum(2, np.ceil(bound / step_m).astype(np.int64) + 1)
    kept = n.copy()
    kept[1:] -= 1  # a segment after the first starts at the previous one's last sample
    which = np.repeat(np.arange(len(seg)), kept)
    step = np.arange(len(which)) - np.repeat(np.cumsum(kept) - kept, kept)
    step[kept[0] :] += 1
    return seg, which, step / (n[which] - 1.0)


def flown_length_m(control_points: FloatArray, terrain: Terrain) -> float:
    """Length of the path as flown over ``terrain`` (3-D, AMSL heights), on samples at most 1 m apart.

    The one definition of path length used by budgets, checks and reports.
    """
    dense = dense_samples(np.asarray(control_points, dtype=np.float64))
    z = terrain.elevation_at(dense[:, :2]) + dense[:, 2]
    return float(np.linalg.norm(np.diff(np.column_stack([dense[:, :2], z]), axis=0), axis=1).sum())


def budget_cap_m(budget_m: float) -> float:
    """The length a plan may use: the budget less ``BUDGET_RESERVE`` (0.5 %), so that finer measurements of
    the same curve over the bilinear terrain, which come out slightly longer, stay within the budget."""
    return budget_m * (1.0 - BUDGET_RESERVE)


BUDGET_RESERVE = 0.005


def check_path(
    uav: UavSpec, control_points: FloatArray, rules: FlightRules, terrain: Terrain, wind: Wind | None = None
) -> PathCheck:
    """Every safety rule, checked on the final curve (never assumed from the optimiser): area, no-fly zones,
    altitude band, length budget, launch and recovery points, the sortie's air time in ``wind`` against the
    endurance less its reserve, the turn radius and, for aircraft that cannot slow down, climb and descent."""
    cp = np.asarray(control_points, dtype=np.float64)
    problems: list[str] = []
    if not np.all(np.isfinite(cp)):
        return PathCheck(uav.uav_id, ("path has NaN or infinite coordinates",), np.inf, -np.inf, np.nan, np.nan, cp)
    dense = dense_samples(cp)
    clearance = float(rules.nfz_clearance_m(dense).min())
    if clearance < _STEP_M / 2:
        problems.append(f"enters a no-fly zone (clearance {clearance:.2f} m)")
    x_min, x_max, y_min, y_max = rules.extent_m
    e = _STEP_M / 2
    outside = (
        (dense[:, 0] < x_min + e) | (dense[:, 0] > x_max - e) | (dense[:, 1] < y_min + e) | (dense[:, 1] > y_max - e)
    )
    if outside.any():
        problems.append(f"leaves the search area at {dense[outside][0, :2].round(1).tolist()} m")
    lo, hi = float(cp[:, 2].min()), float(cp[:, 2].max())
    if lo < rules.alt_min_agl_m - 1e-6 or hi > rules.alt_max_agl_m + 1e-6:
        problems.append(f"altitude {lo:.1f}..{hi:.1f} m AGL outside [{rules.alt_min_agl_m}, {rules.alt_max_agl_m}] m")
    amsl = np.column_stack([dense[:, :2], terrain.elevation_at(dense[:, :2]) + dense[:, 2]])
    length = float(np.linalg.norm(np.diff(amsl, axis=0), axis=1).sum())
    budget_m = uav.path_length_budget_m
    if length > budget_cap_m(budget_m) + 1e-6:
        problems.append(f"length {length:.1f} m exceeds the budget of {budget_m:.1f} m (less its 0.5 % reserve)")
    if np.linalg.norm(cp[0, :2] - uav.start_enu_m) > 1e-6 or np.linalg.norm(cp[-1, :2] - uav.end_enu_m) > 1e-6:
        problems.append("does not start at its launch point and end at its recovery point")
    timing = sortie_timing(amsl, float(cp[0, 2]), float(cp[-1, 2]), uav.speed_m_s, wind or Wind(), uav.limits)
    problems += _flight_problems(uav, cp, amsl, timing, wind or Wind())
    agl = dense[:, 2]
    return PathCheck(
        uav.uav_id, tuple(problems), length, clearance, float(agl.min()), float(agl.max()), dense,
        timing.sortie_s, uav.air_time_budget_s, timing,
    )  # fmt: skip


def _flight_problems(uav: UavSpec, cp: FloatArray, amsl: FloatArray, timing: SortieTiming, wind: Wind) -> list[str]:
    """Air time, turn radius and vertical rates of one sortie."""
    out: list[str] = []
    lim = uav.limits
    if timing.stalled_at is not None:
        at = amsl[timing.stalled_at, :2].round(1).tolist()
        out.append(f"cannot make headway at {at} m in a {wind.speed_m_s:g} m/s wind from {wind.from_deg:g} deg")
    elif timing.sortie_s > uav.air_time_budget_s + 1e-6:
        out.append(
            f"sortie of {timing.sortie_s:.0f} s (takeoff, path, landing) exceeds the endurance of "
            f"{uav.endurance_s:.0f} s less its {100 * uav.reserve_fraction:g} % reserve ({uav.air_time_budget_s:.0f} s)"
        )
    if lim.min_turn_radius_m > 0:
        radius = float(min_turn_radii_m(cp).min())
        if radius < lim.min_turn_radius_m - 1e-6:
            out.append(f"turns with a radius of {radius:.1f} m, below its minimum of {lim.min_turn_radius_m:g} m")
    if not lim.can_slow_down and timing.stalled_at is None:
        climb, descent = required_rates_m_s(amsl, timing.times_s)
        if climb > lim.max_climb_m_s + 1e-6:
            out.append(f"needs a climb of {climb:.1f} m/s, above its maximum of {lim.max_climb_m_s:g} m/s")
        if descent > lim.max_descent_m_s + 1e-6:
            out.append(f"needs a descent of {descent:.1f} m/s, above its maximum of {lim.max_descent_m_s:g} m/s")
    return out
