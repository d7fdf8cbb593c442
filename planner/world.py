"""The planner's world model: lost-person Monte Carlo plus anticipated searcher tracks for a scenario."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from planner.belief_update import Observed
from planner.lost_person import Heatmap, LostPersonModel, WalkerTracks, heatmap_from_positions, snapshot_times_s
from planner.scenario import Scenario
from planner.searcher import SearcherParams, SearcherTrack, simulate_searchers

StageProgress = Callable[[str, float], None]


@dataclass(frozen=True, slots=True)
class WorldParams:
    """How to run the world model."""

    n_walkers: int = 25000
    snapshot_interval_s: float = 60.0
    heatmap_smooth_sigma_cells: float = 1.0
    searchers: SearcherParams = SearcherParams()


@dataclass(frozen=True, slots=True)
class WorldModel:
    """Everything the planner and the evaluator need to know about the incident.

    walkers: lost-person positions from the LKP (t = 0) to the end of the search.
    heatmap: lost-person probability at the start of the search.
    searcher_tracks: anticipated tracks, times since the search start.
    lost_person_time_s, searchers_time_s: wall-clock time each part took.
    observed: what happened up to a plan time (``None``: plan from the search start on the prior, as
    before); the ``pos`` planner then plans from ``observed.at_s`` on the updated belief.
    """

    scenario: Scenario
    walkers: WalkerTracks
    heatmap: Heatmap
    searcher_tracks: tuple[SearcherTrack, ...]
    lost_person_time_s: float
    searchers_time_s: float
    observed: Observed | None = None


def simulate_world(
    scenario: Scenario,
    model: LostPersonModel,
    params: WorldParams,
    rng: np.random.Generator,
    progress: StageProgress | None = None,
    searcher_tracks: tuple[SearcherTrack, ...] | None = None,
    horizon_s: float | None = None,
) -> WorldModel:
    """Run the lost-person model from the LKP to the end of the search (or to ``horizon_s`` since the LKP,
    if earlier: planning needs the belief only while the UAVs fly), then the searchers.

    ``searcher_tracks`` from an earlier run of the same scenario may be passed in to skip re-simulating them.
    """
    end_s = scenario.timing.search_end_s if horizon_s is None else min(horizon_s, scenario.timing.search_end_s)
    times_s = snapshot_times_s(max(end_s, scenario.timing.search_start_s), params.snapshot_interval_s)
    t0 = time.perf_counter()
    walkers = model.simulate(
        scenario.terrain,
        scenario.lkp_enu_m,
        params.n_walkers,
        times_s,
        rng,
        progress=(lambda f: progress(f"lost person ({model.name})", f)) if progress else None,
    )
    t1 = time.perf_counter()
    heatmap = heatmap_from_positions(
        scenario.grid, walkers.positions_at(scenario.timing.search_start_s), params.heatmap_smooth_sigma_cells
    )
    if searcher_tracks is None:
        if progress:
            progress("searchers", 0.0)
        searcher_tracks = tuple(simulate_searchers(scenario.terrain, scenario.sectors, params.searchers))
        if progress:
            progress("searchers", 1.0)
    t2 = time.perf_counter()
    return WorldModel(scenario, walkers, heatmap, searcher_tracks, t1 - t0, t2 - t1)
