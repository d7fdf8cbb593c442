"""Search-effectiveness evaluator, independent of the planner's GP.

Simulated people are swept, in time, by every searcher and UAV at their own speed:

* a UAV sees a disc of radius ``h tan(fov / 2)`` under it (the inscribed circle of a square footprint);
  a person who comes into view is detected with probability ``p(h)``, once per pass (consecutive frames of
  one pass are not independent looks). ``p(h)`` is one of :data:`UAV_CURVES`: ``"gaussian"``
  ``p_max 2^-(h / h_half)^2`` (the curve the planner's sensor model is calibrated to) or ``"logistic"``
  ``p_max / (1 + exp((h - h_half) / w))`` (flat up to about ``h_half - 2 w``, then falling off fast);
* a searcher sees ``searcher_radius_m`` around them and detects with ``searcher_p`` per pass;
* sensors sweep segments between time steps (nothing is skipped between frames); a UAV stops looking
  when it lands, a searcher when they reach the sector exit.

Detections are expectations over the per-pass draws given the people (:mod:`planner.evaluate_passes`).
Two populations give the two headline numbers:

* ``found_pct``: moving people from a lost-person model other than the one planned with, tracked over the
  search; ``mean_time_to_find_s`` is the mean over those found, ``expected_time_to_find_s`` the censored
  mean ``E[min(T_find, T)] = integral of (1 - found(t)) dt``;
* ``pos``: the probability of success in the search-theory sense, for a stationary person distributed as
  the planning heatmap (including the mass outside the area, which no one can find): the planner's own
  belief, not a judgement of it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.errors import require
from planner.evaluate_passes import (
    Found,
    Passes,
    Population,
    expected_found,
    moving_population,
    searcher_passes,
    static_population,
    uav_passes,
)
from planner.lost_person import Heatmap, WalkerTracks
from planner.plan import TimedTrack
from planner.searcher import SearcherTrack

FloatArray = NDArray[np.float64]
UAV_CURVES = ("gaussian", "logistic")


@dataclass(frozen=True, slots=True)
class DetectionParams:
    """The evaluator's detection model (kept apart from the planner's sensor model).

    uav_curve: one of :data:`UAV_CURVES`; uav_p_max: its peak; uav_half_alt_m: the height at which it is
    ``p_max / 2``; uav_logistic_width_m: ``w``, the logistic curve's fall-off width (unused by ``gaussian``).
    """

    camera_fov_deg: float = 60.0
    uav_p_max: float = 0.95
    uav_half_alt_m: float = 70.0
    searcher_radius_m: float = 10.0
    searcher_p: float = 0.7
    time_step_s: float = 2.0
    uav_curve: str = "gaussian"
    uav_logistic_width_m: float = 10.0

    def __post_init__(self) -> None:
        require(0 < self.uav_p_max <= 1, "uav_p_max", "must be in (0, 1]")
        require(self.uav_half_alt_m > 0, "uav_half_alt_m", "must be > 0 m")
        require(0 <= self.searcher_p <= 1, "searcher_p", "must be in [0, 1]")
        require(self.time_step_s > 0, "time_step_s", "must be > 0 s")
        require(self.uav_curve in UAV_CURVES, "uav_curve", f"must be one of {list(UAV_CURVES)}")
        require(self.uav_logistic_width_m > 0, "uav_logistic_width_m", "must be > 0 m")

    def uav_detection_probability(self, alt_agl_m: FloatArray) -> FloatArray:
        """``p(h)``: probability that one pass at ``alt_agl_m`` detects a person in the footprint."""
        h = np.asarray(alt_agl_m, dtype=np.float64)
        if self.uav_curve == "logistic":
            z = np.clip((h - self.uav_half_alt_m) / self.uav_logistic_width_m, -50.0, 50.0)
            return np.asarray(self.uav_p_max / (1.0 + np.exp(z)))
        return np.asarray(self.uav_p_max * np.exp2(-((h / self.uav_half_alt_m) ** 2)))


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
    """Sweep ``people`` (moving, times since the LKP) and a stationary population from the heatmap
    (``rng`` draws the stationary people; detections are expectations, see :mod:`planner.evaluate_passes`)."""
    times = evaluation_times_s(duration_s, params)
    moving = moving_population(people, search_start_s, times)
    static = static_population(static_people(planning_heatmap, n_static, rng), times)
    found = judge(params, times, moving, [uav_passes(uav_tracks, moving, params.camera_fov_deg)],
                  searcher_passes(searcher_tracks, moving, params.searcher_radius_m))  # fmt: skip
    pos_found = judge(params, times, static, [uav_passes(uav_tracks, static, params.camera_fov_deg)],
                      searcher_passes(searcher_tracks, static, params.searcher_radius_m))  # fmt: skip
    return summarise(found, times, pos_found.found_fraction * planning_heatmap.inside_mass)


def evaluation_times_s(duration_s: float, params: DetectionParams) -> FloatArray:
    """The evaluation's time grid, seconds since the search start."""
    return np.arange(0.0, duration_s + 1e-9, params.time_step_s)


def judge(
    params: DetectionParams, times_s: FloatArray, population: Population, uav: list[Passes], searchers: Passes
) -> Found:
    """The expected share of ``population`` found by the UAVs' and the searchers' passes under ``params``."""
    passes = Passes.join([*uav, searchers])
    return expected_found(
        passes, population.n_people, len(times_s), params.uav_detection_probability, params.searcher_p
    )


def summarise(found: Found, times_s: FloatArray, pos_over_time: FloatArray) -> Evaluation:
    """The headline numbers of a found curve (and the belief POS curve beside it)."""
    frac = found.found_fraction
    total = float(frac[-1]) if len(frac) else 0.0
    gained = np.diff(np.r_[0.0, frac])
    return Evaluation(
        found_pct=100.0 * total,
        found_by_uav_pct=100.0 * found.by_uav_fraction,
        mean_time_to_find_s=float(gained @ times_s / total) if total > 1e-12 else float("nan"),
        expected_time_to_find_s=float(np.trapezoid(1.0 - frac, times_s)),
        pos=float(pos_over_time[-1]) if len(pos_over_time) else 0.0,
        times_s=times_s,
        found_fraction=frac,
        pos_over_time=pos_over_time,
    )


def static_people(heatmap: Heatmap, n: int, rng: np.random.Generator) -> FloatArray:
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
