"""One plan request's work (``run_plan``) with an injected planner (a :class:`~gcs.planning.types.Planner`).

The daemon plans the decoded request on the assembled inputs, builds the reply from the typed outcome (the
``plan.geojson`` document of :func:`plan_document` plus the daemon's properties) and stores the summary the
outcome gives. The fake plans fewer UAVs, another method and fewer walkers than asked, so whatever the
daemon replies and stores can only have come from the outcome.
"""

from __future__ import annotations

import asyncio
import json
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gcs.config.load import AppConfig
from gcs.errors import ConfigError
from gcs.outputs.plan_geojson import plan_document
from gcs.planning.types import Planner, PlanRequest
from gcs.service.client import PutItem
from gcs.service.incident import Assembler
from gcs.service.jobs import PlanJob
from gcs.service.planwork import PlanContext, PlanDone, run_plan
from gcs.service.protocol import Code, ServiceError
from gcs.service.requests import parse_plan_request
from gcs.service.store import Store
from planner.errors import InfeasibleRequestError, NoFeasiblePathError
from tests.gcs.service.fake_planners import FailingPlanner, FirstUavPlanner
from tests.gcs.service.helpers import state_of


@dataclass
class Work:
    """Runs plan queries for incident ``t`` (the paper scenario's inputs) into a fresh store."""

    app: AppConfig
    assembler: Assembler
    store: Store
    items: list[PutItem]
    loop: asyncio.AbstractEventLoop

    def run(self, planner: Planner, query: dict[str, str]) -> PlanDone:
        app = self.app
        params = parse_plan_request(query, None, app.service.limits, app.planner_seed, app.planner_method)
        job = PlanJob("t", params, "p1", self.loop.create_future())
        ctx = PlanContext("d1", self.assembler, self.store, planner, threading.Event())
        return run_plan(ctx, job, state_of(self.items), lambda _stage, _fraction: None)


@pytest.fixture
def work(paper_app: AppConfig, paper_items: list[PutItem], tmp_path: Path) -> Iterator[Work]:
    tiles = {it.item_id: it.payload for it in paper_items if it.kind == "dem"}
    assembler = Assembler(paper_app.scenario, paper_app.service, (), lambda _incident, tile: tiles.get(tile))
    store = Store.open(tmp_path)
    loop = asyncio.new_event_loop()
    yield Work(paper_app, assembler, store, paper_items, loop)
    store.close()
    loop.close()


def _uav_path_ids(document: dict[str, Any]) -> list[str]:
    return [f["properties"]["uav_id"] for f in document["features"] if f["properties"]["kind"] == "uav_path"]


def test_the_planner_gets_the_assembled_inputs_and_the_decoded_request(work: Work) -> None:
    planner = FirstUavPlanner(work.app)
    work.run(planner, {"uavs": "uav3,uav2", "time_limit_s": "5", "method": "rrt_star"})
    ((inputs, request),) = planner.calls
    assert request == PlanRequest(("uav3", "uav2"), None, work.app.planner_seed, 5.0, "rrt_star")
    assert inputs.scenario.name == "t" and [u.uav_id for u in inputs.scenario.uav_team.uavs] == ["uav2", "uav3"]
    assert inputs.lost_person.walkers == work.app.scenario.lost_person.walkers
    assert inputs.searchers == work.app.scenario.searchers


def test_the_reply_and_the_stored_summary_come_from_the_outcome(work: Work) -> None:
    planner = FirstUavPlanner(work.app)
    done = work.run(planner, {"seed": "4"})
    (outcome,) = planner.outcomes
    assert outcome.uav_ids == ("uav1",)  # of the three registered vehicles
    reply = json.loads(done.payload)
    base = json.loads(json.dumps(plan_document(outcome)))
    # The planner's document, unchanged, with the daemon's properties after its own.
    assert reply["features"] == base["features"] and _uav_path_ids(reply) == ["uav1"]
    assert list(reply["properties"])[: len(base["properties"])] == list(base["properties"])
    assert {k: reply["properties"][k] for k in base["properties"]} == base["properties"]
    assert reply["properties"]["method"] == "manual"
    assert reply["properties"]["request"]["method"] == work.app.planner_method == "pos"
    summary = done.record.summary
    assert summary["uav_ids"] == ["uav1"] and summary["seed"] == 4
    assert summary["risk"] == outcome.result.risk and summary["planning_time_s"] == outcome.planning_time_s
    assert summary["grid"] == {"n_x": outcome.scenario.grid.n_x, "n_y": outcome.scenario.grid.n_y}
    (stored,) = work.store.plans("t")
    assert stored.summary == summary and stored.request == done.record.request
    assert work.store.plan_document("p1") == reply
    terrain = work.store.plan_terrain("p1")
    assert terrain is not None
    np.testing.assert_allclose(terrain.elevation_amsl_m, outcome.terrain.elevation_amsl_m, atol=1e-3)


@pytest.mark.parametrize(
    ("error", "code", "field_name"),
    [
        (ConfigError("uav_ids", "unknown UAV(s) ['uav9']"), Code.INVALID_REQUEST, "uav_ids"),
        (InfeasibleRequestError("budget_m", "shorter than the straight line"), Code.INVALID_REQUEST, "budget_m"),
        (NoFeasiblePathError("every candidate enters a zone"), Code.PLANNING_FAILED, None),
        (FloatingPointError("overflow"), Code.PLANNING_FAILED, None),
    ],
)
def test_planner_errors_become_coded_refusals_and_store_nothing(
    work: Work, error: Exception, code: str, field_name: str | None
) -> None:
    with pytest.raises(ServiceError) as info:
        work.run(FailingPlanner(error), {})
    assert (info.value.code, info.value.field) == (code, field_name)
    assert work.store.plans("t") == []


def test_unknown_vehicles_are_refused_before_the_planner_runs(work: Work) -> None:
    planner = FirstUavPlanner(work.app)
    with pytest.raises(ServiceError) as info:
        work.run(planner, {"uavs": "uav1,uav9"})
    assert info.value.code == Code.UNKNOWN_UAV and planner.calls == []


def test_replans_share_the_searchers_the_daemons_planner_simulated() -> None:
    from gcs.config.load import load_config
    from gcs.planning.run import ScenarioPlanner
    from gcs.service.planwork import REPLAN_SEED_TIME_S, replan_planner

    params = load_config().planner
    daemon_planner = ScenarioPlanner(params)
    replans = replan_planner(params, 2.0, daemon_planner)
    assert isinstance(replans, ScenarioPlanner) and replans.warm
    assert replans.searchers is daemon_planner.searchers  # one cache: the first replan reuses the plan's tracks
    assert replans.params.adam.time_budget_s == 2.0
    assert replans.params.pos.seed_time_budget_s == min(params.pos.seed_time_budget_s, REPLAN_SEED_TIME_S)
    alone = replan_planner(params, 2.0)
    assert isinstance(alone, ScenarioPlanner) and alone.searchers is not daemon_planner.searchers
