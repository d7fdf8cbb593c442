"""Judging plans: the evaluation people (models other than the planner's), the searchers as they really walk,
and the evaluator run under every combination of ``[evaluation.robustness]``.

:class:`EvaluationBench` is built once per world: it simulates each population of people, re-simulates the
searchers for each deviation (evaluation only: the planner saw the anticipated tracks), and sweeps the
searchers over every population once. :meth:`EvaluationBench.judge` then sweeps a plan's UAVs and judges it
under each people x detection x searchers combination on the same passes.
"""

from __future__ import annotations

import itertools
import zlib
from dataclasses import dataclass, replace

import numpy as np

from gcs.config.evaluation import ANTICIPATED
from gcs.config.load import AppConfig
from gcs.planning.world import make_lost_person_model
from planner.evaluate import (
    Evaluation,
    evaluate,
    evaluation_times_s,
    judge,
    searcher_timed_track,
    static_people,
    summarise,
)
from planner.evaluate_passes import Population, moving_population, searcher_passes, static_population
from planner.evaluate_passes import uav_passes as sweep_uavs
from planner.lost_person import AgentBasedModel, LostPersonModel, WalkerTracks, snapshot_times_s
from planner.plan import PlanResult, TimedTrack
from planner.searcher import deviated_searchers
from planner.world import WorldModel

Combination = tuple[str, str, str]  # (people, detection, searchers)


@dataclass(frozen=True)
class EvaluationSetup:
    """Simulated people for judging plans of one world."""

    people: WalkerTracks


def evaluation_model(config: AppConfig, name: str | None = None) -> LostPersonModel:
    """The model that simulates the people plans are judged on (never the planning model): ``name`` is one of
    ``agent``, ``agent_alt``, ``ring``, ``dynamic`` (default ``[evaluation] lost_person_model``)."""
    e = config.evaluation
    name = name or e.lost_person_model
    if name == "agent":
        return AgentBasedModel(e.agent)
    if name == "agent_alt":
        return AgentBasedModel(e.agent_alt)
    return make_lost_person_model(replace(config.scenario.lost_person, model=name))


def simulate_people(
    config: AppConfig, world: WorldModel, seed: int, name: str | None = None, n_people: int | None = None
) -> WalkerTracks:
    """``n_people`` (default ``[evaluation] people``) people moving from the LKP to the end of the search, from
    the evaluation model ``name``."""
    s = world.scenario
    times = snapshot_times_s(s.timing.search_end_s, config.scenario.lost_person.snapshot_interval_s)
    model = evaluation_model(config, name)
    n = config.evaluation.people if n_people is None else n_people
    return model.simulate(s.terrain, s.lkp_enu_m, n, times, np.random.default_rng(seed))


def evaluation_people(config: AppConfig, world: WorldModel, seed: int) -> EvaluationSetup:
    """People from the headline evaluation model."""
    return EvaluationSetup(simulate_people(config, world, seed))


def evaluate_plan(
    config: AppConfig, world: WorldModel, plan: PlanResult, setup: EvaluationSetup, seed: int
) -> Evaluation:
    """Sweep the plan's UAVs and the anticipated searchers over the evaluation people (and, for POS, a
    stationary person drawn from the world's belief at the search start)."""
    s = world.scenario
    return evaluate(
        uav_tracks(world, plan),
        [searcher_timed_track(t) for t in world.searcher_tracks],
        setup.people,
        world.heatmap,
        s.timing.search_start_s,
        s.timing.search_duration_s,
        config.evaluation.detection,
        np.random.default_rng(seed),
    )


def uav_tracks(world: WorldModel, plan: PlanResult) -> list[TimedTrack]:
    return [p.timed_track(world.scenario.terrain) for p in plan.uav_paths]


def headline_combination(config: AppConfig) -> Combination:
    """People from ``lost_person_model``, the calibrated detection curve, the searchers as anticipated."""
    return (config.evaluation.lost_person_model, "calibrated", ANTICIPATED)


def combinations(config: AppConfig) -> list[Combination]:
    """The headline combination first, then every people x detection x searchers combination of
    ``[evaluation.robustness]``."""
    r = config.evaluation.robustness
    head = headline_combination(config)
    return [head] + [c for c in itertools.product(r.people, r.detection, r.searchers) if c != head]


def population_seed(config: AppConfig, seed: int, name: str) -> int:
    """The seed of population ``name`` in bench seed ``seed`` (the headline's is ``[evaluation] seed + seed``)."""
    base = config.evaluation.seed + seed
    return base if name == config.evaluation.lost_person_model else base + 7919 * (1 + zlib.crc32(name.encode()) % 997)


class EvaluationBench:
    """Everything that does not depend on the plan, for judging many plans of one world on the same people."""

    def __init__(self, config: AppConfig, world: WorldModel, seed: int) -> None:
        s = world.scenario
        e = config.evaluation
        self.config = config
        self.world = world
        self.combinations = combinations(config)
        self.times_s = evaluation_times_s(s.timing.search_duration_s, e.detection)
        names = list(dict.fromkeys(c[0] for c in self.combinations))
        self.populations: dict[str, Population] = {
            n: moving_population(simulate_people(config, world, population_seed(config, seed, n), n),
                                 s.timing.search_start_s, self.times_s)
            for n in names
        }  # fmt: skip
        rng = np.random.default_rng(e.seed + seed + 104729)
        self.static = static_population(static_people(world.heatmap, e.people, rng), self.times_s)
        self.searchers = self._searcher_sets()
        radius = e.detection.searcher_radius_m
        self.searcher_passes = {
            (p, k): searcher_passes(tracks, pop, radius)
            for p, pop in [*self.populations.items(), ("static", self.static)]
            for k, tracks in self.searchers.items()
        }

    def _searcher_sets(self) -> dict[str, list[TimedTrack]]:
        s = self.world.scenario
        out = {ANTICIPATED: [searcher_timed_track(t) for t in self.world.searcher_tracks]}
        for name in dict.fromkeys(c[2] for c in self.combinations):
            if name != ANTICIPATED:
                deviation = self.config.evaluation.searcher_deviations[name]
                tracks = deviated_searchers(s.terrain, s.sectors, self.config.scenario.searchers, deviation)
                out[name] = [searcher_timed_track(t) for t in tracks]
        return out

    def judge(self, plan: PlanResult) -> dict[Combination, Evaluation]:
        """``plan`` under every combination (the POS of each is the belief POS under its detection curve
        and searchers)."""
        tracks = uav_tracks(self.world, plan)
        fov = self.world.scenario.uav_team.camera_fov_deg
        uav = {n: sweep_uavs(tracks, pop, fov) for n, pop in [*self.populations.items(), ("static", self.static)]}
        inside = self.world.heatmap.inside_mass
        out = {}
        for people, detection, searchers in self.combinations:
            params = self.config.evaluation.detection_named(detection)
            passes = self.searcher_passes
            found = judge(params, self.times_s, self.populations[people], [uav[people]], passes[people, searchers])
            belief = judge(params, self.times_s, self.static, [uav["static"]], passes["static", searchers])
            out[people, detection, searchers] = summarise(found, self.times_s, belief.found_fraction * inside)
        return out
