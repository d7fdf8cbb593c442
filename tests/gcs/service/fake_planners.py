"""Fakes of :class:`gcs.planning.types.Planner`, the planner the daemon is given (``Daemon(planner_factory=...)``)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from gcs.config.load import AppConfig
from gcs.planning.run import plan_scenario
from gcs.planning.types import PlanningInputs, PlanOutcome, PlanRequest, StageProgress, StopFn


@dataclass
class FirstUavPlanner:
    """Records what it is asked; plans only the first UAV, with the manual baseline on 200 walkers."""

    app: AppConfig
    calls: list[tuple[PlanningInputs, PlanRequest]] = field(default_factory=list)
    outcomes: list[PlanOutcome] = field(default_factory=list)

    def plan(
        self,
        inputs: PlanningInputs,
        request: PlanRequest,
        should_stop: StopFn | None = None,
        progress: StageProgress | None = None,
    ) -> PlanOutcome:
        self.calls.append((inputs, request))
        few = replace(inputs, lost_person=replace(inputs.lost_person, walkers=200))
        first = (inputs.scenario.uav_team.uavs[0].uav_id,)
        outcome = plan_scenario(few, replace(request, uav_ids=first, method="manual"), self.app.planner)
        self.outcomes.append(outcome)
        return outcome


@dataclass
class FailingPlanner:
    """Raises ``error``, as the planner does for a request it cannot plan."""

    error: Exception

    def plan(
        self,
        inputs: PlanningInputs,
        request: PlanRequest,
        should_stop: StopFn | None = None,
        progress: StageProgress | None = None,
    ) -> PlanOutcome:
        raise self.error
