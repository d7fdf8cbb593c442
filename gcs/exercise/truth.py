"""What the command post does not know in an exercise: the true lost person and how the ground teams walk.

* The person: one walker of the evaluation's lost-person model (never the planner's), from the LKP over the whole
  search. Whether and when they are found: every sensor lays detection hazard on them pass by pass, as the
  evaluator counts it (:mod:`planner.evaluate_passes`); a draw ``u ~ U(0, 1)`` made once per exercise decides:
  found at the first time their probability of having been found, ``1 - exp(-Lambda(t))``, reaches ``u``.
  Drawing once and reading the running hazard makes sortie after sortie one consistent draw.
* The teams: the searchers of the scenario's sectors, simulated as they really walk (an ``[evaluation.searchers]``
  deviation, or as anticipated); what the command post learns of them are their GPS tracks up to now.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gcs.config.evaluation import ANTICIPATED
from gcs.config.load import AppConfig
from gcs.planning.evaluation import evaluation_model
from planner.evaluate import DetectionParams, evaluation_times_s, judge, searcher_timed_track
from planner.evaluate_passes import moving_population, searcher_passes, uav_passes
from planner.lost_person import WalkerTracks, snapshot_times_s
from planner.plan import TimedTrack
from planner.scenario import Scenario
from planner.searcher import deviated_searchers, simulate_searchers

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Found:
    """``time_s`` (since the search start) when the person was found, and by what (``uav`` or ``searcher``)."""

    time_s: float
    by: str


class Truth:
    """The hidden person and the real teams of one exercise (``seed`` draws both and ``u``)."""

    def __init__(self, config: AppConfig, scenario: Scenario, seed: int, searchers: str) -> None:
        rng = np.random.default_rng([config.evaluation.seed, seed, 271828])
        t = scenario.timing
        times = snapshot_times_s(t.search_end_s, config.scenario.lost_person.snapshot_interval_s)
        self.person: WalkerTracks = evaluation_model(config).simulate(scenario.terrain, scenario.lkp_enu_m, 1,
                                                                      times, rng)  # fmt: skip
        self.u = float(rng.uniform())
        self.detection: DetectionParams = config.evaluation.detection
        self.search_start_s = t.search_start_s
        self.times_s = evaluation_times_s(t.search_duration_s, self.detection)
        self.population = moving_population(self.person, t.search_start_s, self.times_s)
        self.searchers = searchers
        if searchers == ANTICIPATED:
            tracks = simulate_searchers(scenario.terrain, scenario.sectors, config.scenario.searchers)
        else:
            deviation = config.evaluation.searcher_deviations[searchers]
            tracks = deviated_searchers(scenario.terrain, scenario.sectors, config.scenario.searchers, deviation)
        self.team_tracks = [(f"{tr.sector_id}-{tr.searcher_id}", searcher_timed_track(tr)) for tr in tracks]

    def position_at(self, t_s: float) -> FloatArray:
        """Where the person is ``t_s`` after the search start (ENU m)."""
        return np.asarray(self.person.positions_at(self.search_start_s + t_s)[0], dtype=np.float64)

    def found(self, uav_tracks: list[TimedTrack], until_s: float) -> Found | None:
        """Found by ``until_s`` by the UAVs' flown tracks and the teams' real tracks (``None``: not yet)."""
        people = self.population
        teams = searcher_passes([t for _, t in self.team_tracks], people, self.detection.searcher_radius_m)
        uav = uav_passes(uav_tracks, people, self.detection.camera_fov_deg)
        with_uav = judge(self.detection, self.times_s, people, [uav], teams).found_fraction
        k = int(np.searchsorted(with_uav, self.u, side="left"))
        if k >= len(self.times_s) or self.times_s[k] > until_s:
            return None
        teams_only = judge(self.detection, self.times_s, people, [], teams).found_fraction
        return Found(float(self.times_s[k]), "searcher" if teams_only[k] >= self.u else "uav")

    def walked_until(self, t_s: float) -> list[tuple[str, TimedTrack]]:
        """Each team member's track as walked by ``t_s`` after the search start (those who set off)."""
        walked = ((track_id, tr.until(t_s)) for track_id, tr in self.team_tracks)
        return [(track_id, tr) for track_id, tr in walked if tr is not None]
