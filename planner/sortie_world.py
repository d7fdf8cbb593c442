"""The world as it stands at a later sortie: the same incident, its clock moved on.

A search runs for hours and the UAVs fly one sortie after another. Sortie ``k`` launches ``offset_s`` after
the search start; the planner sees it as a search that starts then:

* the search start moves on by ``offset_s`` (times since the LKP stay as they are, so the walkers' tracks
  are read from the new start on), and the search is that much shorter;
* the anticipated searchers keep walking where they would be by then: their tracks from ``offset_s`` on, times
  shifted (:func:`planner.searcher.tracks_from`, as the daemon's plans from ``at_utc`` count them), so only the
  coverage still to come counts;
* the walkers may be replaced by a resample of a weighted belief (:func:`resample_walkers`): the planner's
  particles are equally weighted, and resampling by weight is an unbiased way to hand it a belief in which
  "searched, not found" and clues have moved the mass;
* the heatmap is rebuilt from the walkers at the new start.

Plans made on such a world have times since the new start; :func:`shifted_track` puts a flown track back on
the incident's clock (times since the real search start).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from planner.errors import require
from planner.lost_person import WalkerTracks, heatmap_from_positions
from planner.plan import TimedTrack
from planner.searcher import tracks_from
from planner.world import WorldModel

FloatArray = NDArray[np.float64]


def world_at(
    world: WorldModel, offset_s: float, walkers: WalkerTracks | None = None, smooth_sigma_cells: float = 1.0
) -> WorldModel:
    """``world`` as a search that starts ``offset_s`` after its real start (see the module docstring)."""
    timing = world.scenario.timing
    require(
        0.0 <= offset_s < timing.search_duration_s,
        "offset_s",
        f"must be in [0, {timing.search_duration_s:g}) s (the search), got {offset_s:g} s",
    )
    walkers = world.walkers if walkers is None else walkers
    new_timing = replace(
        timing, search_start_s=timing.search_start_s + offset_s, search_duration_s=timing.search_duration_s - offset_s
    )
    scenario = replace(world.scenario, timing=new_timing)
    heatmap = heatmap_from_positions(
        scenario.grid, walkers.positions_at(new_timing.search_start_s), smooth_sigma_cells
    )
    searchers = tracks_from(world.searcher_tracks, offset_s)
    return replace(world, scenario=scenario, walkers=walkers, heatmap=heatmap, searcher_tracks=searchers)


def resample_walkers(walkers: WalkerTracks, weights: FloatArray, n: int, rng: np.random.Generator) -> WalkerTracks:
    """``n`` walkers drawn with replacement in proportion to ``weights`` (systematic resampling: low variance)."""
    w = np.asarray(weights, dtype=np.float64)
    require(w.shape == (walkers.n_walkers,), "weights", f"must be ({walkers.n_walkers},), got {w.shape}")
    require(bool(np.all(w >= 0)) and float(w.sum()) > 0, "weights", "must be >= 0 with a positive sum")
    cdf = np.cumsum(w / w.sum())
    u = (rng.uniform() + np.arange(n)) / n
    pick = np.minimum(np.searchsorted(cdf, u, side="right"), walkers.n_walkers - 1)
    return walkers.subset(pick)


def shifted_track(track: TimedTrack, offset_s: float) -> TimedTrack:
    """``track`` with ``offset_s`` added to its times (a later sortie's track on the incident's clock)."""
    return replace(track, times_s=track.times_s + offset_s)
