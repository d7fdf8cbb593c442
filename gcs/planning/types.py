"""The planning seam's values: what to plan, on what, what came out, and who plans.

:class:`PlanRequest` says what to plan, :class:`PlanningInputs` on what (the scenario and how to simulate its
world), :class:`PlanOutcome` what :func:`gcs.planning.run.plan_scenario` made of them, and :class:`Planner` is
what the daemon plans with. The CLI, the daemon, the benchmarks and the demo pass these values;
``gcs.outputs.plan_geojson.plan_document`` turns an outcome into the ``plan.geojson`` document afterwards.

Light to import: nothing here loads torch (``gcs.planning.run`` does), so the daemon can decode requests and
assemble incidents before the planner has loaded.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

from gcs.config.planner import DEFAULT_METHOD, METHODS  # re-exported: the planning seam's method names
from gcs.config.scenario import LostPersonConfig
from gcs.errors import ConfigError
from planner.belief_update import Observed
from planner.plan import PlanResult
from planner.scenario import Scenario
from planner.searcher import SearcherParams
from planner.terrain import Terrain
from planner.world import WorldModel

if TYPE_CHECKING:
    from planner.context import PlanningContext  # loads torch; only gcs.planning.run builds one

StopFn = Callable[[], bool]
StageProgress = Callable[[str, float], None]


@dataclass(frozen=True, slots=True)
class PlanRequest:
    """What to plan: which UAVs (None = all), a per-UAV budget override, the seed, a time limit, a method."""

    uav_ids: tuple[str, ...] | None = None
    budget_m: float | None = None
    seed: int = 0
    time_limit_s: float | None = None
    method: str = DEFAULT_METHOD

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ConfigError("method", f"must be one of {list(METHODS)}, got {self.method!r}")
        if self.budget_m is not None and not (math.isfinite(self.budget_m) and self.budget_m > 0):
            raise ConfigError("budget_m", f"must be a positive number of metres, got {self.budget_m!r}")
        if self.time_limit_s is not None and not (math.isfinite(self.time_limit_s) and self.time_limit_s > 0):
            raise ConfigError("time_limit_s", f"must be a positive number of seconds, got {self.time_limit_s!r}")


@dataclass(frozen=True, slots=True)
class PlanningInputs:
    """What planning needs of an incident: its scenario, and how to simulate its lost person and searchers.

    Built once from the configuration (``gcs.planning.world.planning_inputs``). The lost person starts from
    ``scenario.lkp_enu_m`` (which was built from ``lost_person.lkp_enu_m``). ``observed``: what happened up to
    a plan time (the daemon's tracks and clues, :mod:`gcs.service.belief`); ``None`` plans from the search start
    on the prior."""

    scenario: Scenario
    lost_person: LostPersonConfig
    searchers: SearcherParams
    observed: Observed | None = None


@dataclass(frozen=True, slots=True)
class PlanOutcome:
    """A finished plan: its result, the context it was planned in (the world, with the scenario restricted to
    the requested UAVs, and the planner parameters used), its seed and the wall-clock time of the request."""

    result: PlanResult
    context: PlanningContext
    seed: int
    planning_time_s: float

    @property
    def world(self) -> WorldModel:
        return self.context.world

    @property
    def scenario(self) -> Scenario:
        return self.context.world.scenario

    @property
    def terrain(self) -> Terrain:
        return self.context.world.scenario.terrain

    @property
    def uav_ids(self) -> tuple[str, ...]:
        """The UAVs the plan has a path for, in the result's order."""
        return tuple(p.uav_id for p in self.result.uav_paths)

    @property
    def risk_kind(self) -> str:
        return self.context.params.risk.kind

    @property
    def risk_pct_of_no_uav(self) -> float:
        return self.result.risk_pct_of_no_uav

    @property
    def stopped_early(self) -> bool:
        return self.result.stopped_early


class Planner(Protocol):
    """Plans one request on an incident's inputs (the daemon's is ``gcs.planning.run.ScenarioPlanner``; tests
    inject their own). Raises the planner's errors (``InvalidScenarioError``, ``NoFeasiblePathError``, ...)."""

    def plan(
        self,
        inputs: PlanningInputs,
        request: PlanRequest,
        should_stop: StopFn | None = None,
        progress: StageProgress | None = None,
    ) -> PlanOutcome: ...
