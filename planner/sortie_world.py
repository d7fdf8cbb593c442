"""The world as it stands at a later sortie: the same incident, its clock moved on.

A search runs for hours and the UAVs fly one sortie after another. Sortie ``k`` launches ``offset_s`` after
the search start; the planner sees it as a search that starts then:

* the search start moves on by ``offset_s`` (times since the LKP stay as they are, so the walkers' tracks
  are read from the new start on), and the search is that much shorter;
* the anticipated searchers keep walking where they would be by then: their tracks from ``offset_s`` on, times
  shifted (:func:`planner.searcher.tracks_from`, as the daemon's plans from ``at_utc`` count them), so only the
  coverage still to come counts;
* the heatmap is rebuilt from the walkers at the new start.

Plans made on such a world have times since the new start; :func:`shifted_track` puts a flown track back on
the incident's clock (times since the real search start).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from planner.errors import require
from planner.lost_person import heatmap_from_positions
from planner.plan import TimedTrack
from planner.searcher import tracks_from
from planner.world import WorldModel

FloatArray = NDArray[np.float64]


def world_at(world: WorldModel, offset_s: float, smooth_sigma_cells: float = 1.0) -> WorldModel:
    """``world`` as a search that starts ``offset_s`` after its real start (see the module docstring)."""
    timing = world.scenario.timing
    require(
        0.0 <= offset_s < timing.search_duration_s,
        "offset_s",
        f"must be in [0, {timing.search_duration_s:g}) s (the search), got {offset_s:g} s",
    )
    new_timing = replace(
        timing, search_start_s=timing.search_start_s + offset_s, search_duration_s=timing.search_duration_s - offset_s
    )
    scenario = replace(world.scenario, timing=new_timing)
    positions = world.walkers.positions_at(new_timing.search_start_s)
    heatmap = heatmap_from_positions(scenario.grid, positions, smooth_sigma_cells)
    searchers = tracks_from(world.searcher_tracks, offset_s)
    return replace(world, scenario=scenario, heatmap=heatmap, searcher_tracks=searchers)


def shifted_track(track: TimedTrack, offset_s: float) -> TimedTrack:
    """``track`` with ``offset_s`` added to its times (a later sortie's track on the incident's clock)."""
    return replace(track, times_s=track.times_s + offset_s)
