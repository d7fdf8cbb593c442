"""Judging plans: the evaluation people (a model other than the planner's) and the evaluator run."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from gcs.config.load import AppConfig
from gcs.planning.world import make_lost_person_model
from planner.evaluate import Evaluation, evaluate, searcher_timed_track
from planner.lost_person import AgentBasedModel, LostPersonModel, WalkerTracks, snapshot_times_s
from planner.plan import PlanResult
from planner.world import WorldModel


@dataclass(frozen=True)
class EvaluationSetup:
    """Simulated people for judging plans of one world."""

    people: WalkerTracks


def evaluation_model(config: AppConfig) -> LostPersonModel:
    """The model that simulates the people plans are judged on (never the planning model)."""
    e = config.evaluation
    if e.lost_person_model == "agent":
        return AgentBasedModel(e.agent)
    return make_lost_person_model(replace(config.scenario.lost_person, model=e.lost_person_model))


def evaluation_people(config: AppConfig, world: WorldModel, seed: int) -> EvaluationSetup:
    """People moving from the LKP to the end of the search, from the evaluation model."""
    s = world.scenario
    model = evaluation_model(config)
    times = snapshot_times_s(s.timing.search_end_s, config.scenario.lost_person.snapshot_interval_s)
    people = model.simulate(s.terrain, s.lkp_enu_m, config.evaluation.people, times, np.random.default_rng(seed))
    return EvaluationSetup(people)


def evaluate_plan(
    config: AppConfig, world: WorldModel, plan: PlanResult, setup: EvaluationSetup, seed: int
) -> Evaluation:
    """Sweep the plan's UAVs and the searchers over the evaluation people (and, for POS, a stationary
    person drawn from the world's belief at the search start)."""
    s = world.scenario
    uavs = [p.timed_track(s.terrain) for p in plan.uav_paths]
    searchers = [searcher_timed_track(t) for t in world.searcher_tracks]
    return evaluate(
        uavs,
        searchers,
        setup.people,
        world.heatmap,
        s.timing.search_start_s,
        s.timing.search_duration_s,
        config.evaluation.detection,
        np.random.default_rng(seed),
    )
