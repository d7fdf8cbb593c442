"""Plan -> missions -> MAVSDK upload to mock PX4/ArduPilot vehicles (real UDP), through the daemon's API."""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator

import pytest

from gcs.service.client import Client, PutItem, RequestError
from gcs.service.daemon import Daemon
from gcs.service.embedded import RunningDaemon
from gcs.service.protocol import Code
from gcs.service.uplink import DefaultUplink
from gcs.uplink.timing import UploadTiming
from sitl_mocks.runner import MockRunner
from tests.integration.conftest import CRAFT, FAST_UPLINK, daemon_app, endpoint, needs_planner, registrations


@pytest.fixture(scope="module")
def daemon(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RunningDaemon]:
    app = daemon_app(
        tmp_path_factory.mktemp("up"), ("alpha", "bravo", "charlie"), listen=endpoint(), more={"uplink": FAST_UPLINK}
    )
    with RunningDaemon(Daemon(app)) as running:
        yield running


@needs_planner
def test_upload_puts_the_plan_on_every_vehicle(
    daemon: RunningDaemon, mocks: tuple[MockRunner, int], open_client: Callable[..., Client], paper_items: list[PutItem]
) -> None:
    runner, port = mocks
    c = open_client(daemon.daemon.app, "alpha")
    assert all(a["ok"] for a in c.put_many(registrations(paper_items, port)))
    plan_id = c.plan(time_limit_s=1.0)["properties"]["plan_id"]
    reply = c.upload("latest", timeout_s=120.0)
    assert reply["plan_id"] == plan_id and sorted(reply["results"]) == ["uav1", "uav2", "uav3"]
    for uav_id, sysid, flavour in CRAFT:
        result = reply["results"][uav_id]
        assert result["ok"] and result["stage"] == "done" and result["verified"]["mission"] > 0, result
        sent = c.mission(uav_id, plan_id)["mission"]
        held = runner.inspect(sysid, lambda v: v.store.items(0))
        # The vehicle holds the converted mission (ArduPilot reports its own home as item 0).
        first = 1 if flavour == "ardupilot" else 0
        assert len(held) == len(sent)
        assert [(h.command, h.x, h.y) for h in held[first:]] == [(s["command"], s["x"], s["y"]) for s in sent[first:]]
    status = c.status()
    assert {v["uav_id"]: v["link"]["state"] for v in status["fleet"]} == {"uav1": "up", "uav2": "up", "uav3": "up"}
    assert daemon.daemon.store.last_uploads("alpha")[0].plan_id == plan_id  # stored


@needs_planner
def test_a_vehicle_that_does_not_answer_fails_alone(
    daemon: RunningDaemon, mocks: tuple[MockRunner, int], open_client: Callable[..., Client], paper_items: list[PutItem]
) -> None:
    _, port = mocks
    c = open_client(daemon.daemon.app, "bravo")
    assert all(a["ok"] for a in c.put_many(registrations(paper_items, port, extra=("ghost",))))
    plan_id = c.plan(time_limit_s=1.0)["properties"]["plan_id"]
    with pytest.raises(RequestError) as info:
        c.upload(plan_id, ["uav1", "ghost"], timeout_s=120.0)
    err = info.value.body
    assert err["code"] == Code.UPLOAD_FAILED and err["plan_id"] == plan_id
    assert err["results"]["uav1"]["ok"] and not err["results"]["ghost"]["ok"]
    assert err["results"]["ghost"]["reason"] == "NOT_DISCOVERED"
    links = {v["uav_id"]: v["link"]["state"] for v in c.status()["fleet"]}
    assert links["uav1"] == "up" and links["ghost"] == "down"


@needs_planner
def test_a_second_upload_to_connected_vehicles_spends_no_time_connecting_or_discovering(
    daemon: RunningDaemon,
    mocks: tuple[MockRunner, int],
    open_client: Callable[..., Client],
    paper_items: list[PutItem],
    caplog: pytest.LogCaptureFixture,
) -> None:
    _, port = mocks
    caplog.set_level(logging.INFO, logger="gcs.service.fleetops")
    c = open_client(daemon.daemon.app, "charlie")
    assert all(a["ok"] for a in c.put_many(registrations(paper_items, port)))
    plan_id = c.plan(time_limit_s=1.0)["properties"]["plan_id"]
    uplink = daemon.daemon.uplink
    assert isinstance(uplink, DefaultUplink) and uplink.fleet_thread is not None
    fleet = uplink.fleet_thread.fleet
    first = c.upload(plan_id, timeout_s=120.0)
    known = (fleet.sdk, fleet.discoveries, fleet.connections)
    second = c.upload(plan_id, timeout_s=120.0)
    assert all(r["ok"] for r in (*first["results"].values(), *second["results"].values()))
    assert (fleet.sdk, fleet.discoveries, fleet.connections) == known and fleet.sdk is known[0]
    timings = [(r.getMessage(), getattr(r, "upload_timing", None)) for r in caplog.records]
    logged = [(m, t) for m, t in timings if isinstance(t, UploadTiming) and f"charlie/{plan_id}" in m]
    assert len(logged) == 2
    message, timing = logged[1]
    assert (timing.connect_s, timing.discovery_s) == (0.0, 0.0) and "discovery 0.000 s" in message
    assert set(timing.vehicles) == {"uav1", "uav2", "uav3"}
    assert all(t.upload_s > 0.0 and t.verify_s > 0.0 for t in timing.vehicles.values())
