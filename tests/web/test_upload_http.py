"""The page's Upload action end to end: an operator's POST uploads the latest plan to mock vehicles (real MAVSDK
over UDP) through the daemon's own upload, and the progress reaches the event stream."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator

import pytest

from gcs.service.client import Client, PutItem
from sitl_mocks.runner import MockRunner
from tests.integration.conftest import FAST_UPLINK, mocks, needs_planner, registrations, wait_until
from tests.web.conftest import INCIDENT, OPERATOR, ZENOH_DIR, Served, acl_config, http, serve
from tests.web.test_http import EventReader

__all__ = ["mocks"]  # the module fixture of tests/integration: one PX4 and two ArduPilot mocks


@pytest.fixture(scope="module")
def with_fleet(
    tmp_path_factory: pytest.TempPathFactory, mocks: tuple[MockRunner, int], paper_items: list[PutItem]
) -> Iterator[tuple[Served, Client]]:
    tmp = tmp_path_factory.mktemp("upload")
    served = serve(tmp / "data", zenoh_config_file=acl_config(tmp), more={"uplink": FAST_UPLINK})
    client = Client.open(served.app.client, INCIDENT, zenoh_config_file=str(ZENOH_DIR / "client-operator.json5"))
    client.wait_for_daemon(10.0)
    client.put_many(registrations(paper_items, mocks[1]))
    wait_until(lambda: client.status()["ready"], timeout_s=20.0)
    yield served, client
    client.close()
    served.running.stop()


@needs_planner
def test_an_operator_uploads_the_latest_plan_from_the_page(with_fleet: tuple[Served, Client]) -> None:
    served, client = with_fleet
    plan_id = client.plan(time_limit_s=1.0)["properties"]["plan_id"]
    events = EventReader(f"{served.url}/api/{INCIDENT}/events")
    try:
        wait_until(lambda: any(k == "hello" for _, k, _ in events.events))
        t0 = time.monotonic()
        body = {"plan_id": "latest", "uav_ids": ["uav1", "uav2"]}
        status, _, reply = http(f"{served.url}/api/{INCIDENT}/upload", "POST", body, auth=OPERATOR, timeout_s=120.0)
        assert status == 200, reply
        result = json.loads(reply)
        assert result["plan_id"] == plan_id and set(result["results"]) == {"uav1", "uav2"}
        assert all(r["ok"] and r["verified"]["mission"] > 0 for r in result["results"].values())
        done = wait_until(lambda: events.first("upload", t0, lambda d: d.get("state") == "done"), 5.0)
        assert done[1]["plan_id"] == plan_id
        assert events.first("upload", t0, lambda d: d.get("state") == "running") is not None
    finally:
        events.close()
    fleet = {v["uav_id"]: v["link"] for v in client.status()["fleet"]}
    assert fleet["uav1"]["plan_id"] == fleet["uav2"]["plan_id"] == plan_id  # stored as any upload is
    state = json.loads(http(f"{served.url}/api/{INCIDENT}/state")[2])
    assert state["upload_progress"]["state"] == "done"
