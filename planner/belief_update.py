"""The belief after what actually happened: lost-person particles reweighted by "searched, not found" and clues.

Each particle ``i`` is one walker of the planning lost-person model (its whole track over time, so it is
propagated to any time by reading its track). Prior weights are equal. What was actually searched (GPS tracks
of searchers and UAVs, each with its own detection model) puts a detection hazard ``Lambda_i`` on each
particle, pass by pass as the evaluator counts it (:mod:`planner.evaluate_passes`: a searcher detects with
``searcher_p`` within ``searcher_radius_m``, a UAV with ``p(h)`` inside its footprint); the person has not been
found, so particle ``i``'s likelihood is ``exp(-Lambda_i)``.

A clue (a found object, a sighting) at point ``c`` at time ``t`` with confidence ``k`` in ``[0, 1]`` has the
likelihood ``(1 - k) / A + k N(|x_i(t) - c|; sigma)``: with probability ``k`` the person was near the clue
point then (a 2-D normal of standard deviation ``sigma_m``), else the clue says nothing (uniform over the
search area ``A``). Weights are the normalised product of the prior and the likelihoods.

``pos_so_far`` is the probability that the search should already have found the person: ``1 - mean_i
exp(-Lambda_i)`` over the prior, before clues.

:class:`Observed` is everything that happened up to a plan time (tracks grouped by detection model, clues);
the planner reads it from :attr:`planner.world.WorldModel.observed` and plans on :func:`observed_belief`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.errors import require
from planner.evaluate import DetectionParams
from planner.evaluate_passes import Passes, hazard_per_person, searcher_passes, snapshot_population, uav_passes
from planner.grid import GridSpec
from planner.lost_person import WalkerTracks
from planner.plan import TimedTrack

FloatArray = NDArray[np.float64]
CHUNK_PARTICLES = 5000


@dataclass(frozen=True, slots=True)
class Clue:
    """A clue: where (``xy_enu_m``), when (``time_s`` since the LKP), how sure (``confidence`` in [0, 1]) and
    how precisely it places the person (``sigma_m``)."""

    xy_enu_m: FloatArray
    time_s: float
    confidence: float
    sigma_m: float = 100.0

    def __post_init__(self) -> None:
        require(0.0 <= self.confidence <= 1.0, "confidence", f"must be in [0, 1], got {self.confidence}")
        require(self.sigma_m > 0, "sigma_m", f"must be > 0 m, got {self.sigma_m}")
        require(math.isfinite(self.time_s) and self.time_s >= 0, "time_s", f"must be >= 0 s, got {self.time_s}")


@dataclass(frozen=True, slots=True)
class Searched:
    """What was actually searched: ``uav`` and ``searcher`` tracks (times since the search start) and the
    detection model each kind had; ``until_s`` (since the search start) is the end of what is known."""

    uav: tuple[TimedTrack, ...]
    searcher: tuple[TimedTrack, ...]
    detection: DetectionParams
    until_s: float


@dataclass(frozen=True, slots=True)
class Observed:
    """What happened up to the plan time ``at_s`` (since the LKP): what was searched, one :class:`Searched` per
    detection model (hazards add up), the clues, and the area ``area_m2`` a clue's uninformative part spreads
    over. ``at_s`` is where a plan starts: the UAVs launch then, the searchers' remaining coverage is after it."""

    at_s: float
    searched: tuple[Searched, ...]
    clues: tuple[Clue, ...]
    area_m2: float

    def __post_init__(self) -> None:
        require(math.isfinite(self.at_s) and self.at_s >= 0, "at_s", f"must be >= 0 s, got {self.at_s}")
        require(self.area_m2 > 0, "area_m2", f"must be > 0 m^2, got {self.area_m2}")


@dataclass(frozen=True, slots=True)
class Belief:
    """Weighted particles: ``weights (n,)`` summing to 1 over ``walkers``; ``pos_so_far`` as above."""

    walkers: WalkerTracks
    weights: FloatArray
    pos_so_far: float


def searched_hazard(walkers: WalkerTracks, searched: Searched, search_start_s: float) -> FloatArray:
    """``(n,)`` the hazard that what was searched up to ``until_s`` put on each particle."""
    times = np.arange(0.0, searched.until_s + 1e-9, searched.detection.time_step_s)
    d = searched.detection
    out = np.zeros(walkers.n_walkers)
    if len(times) < 2:
        return out
    for lo in range(0, walkers.n_walkers, CHUNK_PARTICLES):
        part = WalkerTracks(walkers.times_s, walkers.positions_enu_m[:, lo : lo + CHUNK_PARTICLES], walkers.model_name)
        population = snapshot_population(part, search_start_s, times)
        passes = Passes.join([
            uav_passes(list(searched.uav), population, d.camera_fov_deg),
            searcher_passes(list(searched.searcher), population, d.searcher_radius_m),
        ])  # fmt: skip
        out[lo : lo + CHUNK_PARTICLES] = hazard_per_person(
            passes, population.n_people, d.uav_detection_probability, d.searcher_p
        )
    return out


def clue_log_likelihood(walkers: WalkerTracks, clue: Clue, area_m2: float) -> FloatArray:
    """``(n,)`` ``log((1 - k) / A + k N(d; sigma))`` of each particle for ``clue`` (see the module docstring)."""
    xy = np.asarray(walkers.positions_at(clue.time_s), dtype=np.float64)
    d2 = np.sum((xy - np.asarray(clue.xy_enu_m, dtype=np.float64)) ** 2, axis=1)
    normal = np.exp(-0.5 * d2 / clue.sigma_m**2) / (2.0 * math.pi * clue.sigma_m**2)
    return np.log((1.0 - clue.confidence) / area_m2 + clue.confidence * normal + 1e-300)


def update_belief(
    walkers: WalkerTracks, searched: Searched, search_start_s: float, clues: tuple[Clue, ...], area_m2: float
) -> Belief:
    """The particles reweighted by everything searched and every clue."""
    return _reweighted(walkers, searched_hazard(walkers, searched, search_start_s), clues, area_m2)


def observed_belief(walkers: WalkerTracks, observed: Observed, search_start_s: float) -> Belief:
    """The particles reweighted by everything in ``observed`` (each detection model's tracks, every clue)."""
    hazard = np.zeros(walkers.n_walkers)
    for searched in observed.searched:
        hazard += searched_hazard(walkers, searched, search_start_s)
    return _reweighted(walkers, hazard, observed.clues, observed.area_m2)


def _reweighted(walkers: WalkerTracks, hazard: FloatArray, clues: tuple[Clue, ...], area_m2: float) -> Belief:
    log_w = -hazard
    for clue in clues:
        log_w = log_w + clue_log_likelihood(walkers, clue, area_m2)
    w = np.exp(log_w - log_w.max())
    return Belief(walkers, w / w.sum(), float(1.0 - np.mean(np.exp(-hazard))))


def total_variation(p: FloatArray, q: FloatArray) -> float:
    """``0.5 sum |p - q|`` of two probability vectors (e.g. belief grids with their outside mass appended)."""
    return 0.5 * float(np.abs(np.asarray(p) - np.asarray(q)).sum())


def belief_grid(belief: Belief, grid: GridSpec, at_s: float) -> tuple[FloatArray, float]:
    """The probability per cell of ``grid`` at ``at_s`` (since the LKP), ``(n_y, n_x)``, and the mass outside."""
    xy = np.asarray(belief.walkers.positions_at(at_s), dtype=np.float64)
    idx = grid.flat_index(xy)
    inside = idx >= 0
    cells = np.bincount(idx[inside], weights=belief.weights[inside], minlength=grid.n_cells)
    return np.asarray(cells, dtype=np.float64).reshape(grid.shape), float(belief.weights[~inside].sum())


def poa_per_region(belief: Belief, inside: dict[str, NDArray[np.bool_]]) -> dict[str, float]:
    """Probability of area of each region, given a mask per region of which particles lie in it at the time
    of interest (from :func:`particle_positions`)."""
    return {name: float(belief.weights[mask].sum()) for name, mask in inside.items()}


def particle_positions(belief: Belief, at_s: float) -> FloatArray:
    """``(n, 2)`` the particles' positions at ``at_s`` (since the LKP)."""
    return np.asarray(belief.walkers.positions_at(at_s), dtype=np.float64)
