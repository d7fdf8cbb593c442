"""``Daemon(app, planner_factory=...)``: the daemon plans with the planner it is given, over the real API."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from gcs.config.load import DEFAULT_SCENARIO, load_config
from gcs.planning.types import PlanRequest
from gcs.service.client import Client, PutItem
from gcs.service.daemon import Daemon
from gcs.service.embedded import RunningDaemon
from tests.gcs.service.fake_planners import FirstUavPlanner
from tests.integration.conftest import daemon_app, endpoint


def test_the_injected_planner_plans_and_its_outcome_is_replied_and_listed(
    tmp_path: Path, open_client: Callable[..., Client], paper_items: list[PutItem]
) -> None:
    # a [planner] method other than the shipped one: a request that names none plans with the configured one
    risk = {"planner": {"time_budget_s": 1.0, "method": "risk"}}
    app = daemon_app(tmp_path, ("alpha",), listen=endpoint(), more=risk)
    fake = FirstUavPlanner(app)
    with RunningDaemon(Daemon(app, planner_factory=lambda: fake)):
        c = open_client(app, "alpha")
        assert all(a["ok"] for a in c.put_many(paper_items))
        document = c.plan(uav_ids=["uav2", "uav3"], budget_m=2500.0, timeout_s=60.0)
        ((inputs, request),) = fake.calls
        assert request == PlanRequest(("uav2", "uav3"), 2500.0, app.planner_seed, None, "risk")
        assert app.planner_method == "risk" != load_config(DEFAULT_SCENARIO).planner_method
        assert [u.uav_id for u in inputs.scenario.uav_team.uavs] == ["uav2", "uav3"]
        (outcome,) = fake.outcomes
        props = document["properties"]
        assert props["method"] == "manual" and props["risk"] == outcome.result.risk
        assert [f["properties"]["uav_id"] for f in document["features"] if f["properties"]["kind"] == "uav_path"] == [
            "uav2"
        ]
        (listed,) = c.status()["plans"]
        assert listed["plan_id"] == props["plan_id"] and listed["uav_ids"] == ["uav2"]
        assert listed["seed"] == app.planner_seed and props["request"]["seed"] is None
