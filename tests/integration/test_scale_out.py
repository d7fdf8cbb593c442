"""Two daemons on one Zenoh network share the work: each serves (and plans) the incidents it owns."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from gcs.service.client import Client, PutItem, RequestError
from gcs.service.daemon import Daemon, ServiceStartError
from gcs.service.embedded import RunningDaemon
from gcs.service.protocol import Code
from tests.integration.conftest import daemon_app, endpoint, needs_planner, wait_until


@pytest.fixture(scope="module")
def pair(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[RunningDaemon, RunningDaemon]]:
    """Daemon A (router, owns alpha) and daemon B (a router connected to A, owns bravo, rejects a second plan)."""
    tmp = tmp_path_factory.mktemp("pair")
    ep = endpoint()
    a = daemon_app(tmp / "a", ("alpha",), listen=ep, daemon_id="gcs-a")
    b = daemon_app(tmp / "b", ("bravo",), connect=(ep,), daemon_id="gcs-b", plan_queue_policy="reject")
    with RunningDaemon(Daemon(a)) as first, RunningDaemon(Daemon(b)) as second:
        yield first, second


@pytest.fixture
def via_a(pair: tuple[RunningDaemon, RunningDaemon], open_client: Callable[..., Client]) -> Callable[[str], Client]:
    """Clients connect to daemon A only; requests for B's incidents are routed through A."""
    return lambda incident: open_client(pair[0].daemon.app, incident)


def test_each_incident_is_served_by_its_owner(via_a: Callable[[str], Client], paper_items: list[PutItem]) -> None:
    alpha, bravo = via_a("alpha"), via_a("bravo")
    assert alpha.wait_for_daemon(owner=True) == "gcs-a" and bravo.wait_for_daemon(owner=True) == "gcs-b"
    assert all(a["ok"] for a in alpha.put_many(paper_items)) and all(a["ok"] for a in bravo.put_many(paper_items))
    assert alpha.status()["daemon_id"] == "gcs-a" and bravo.status()["daemon_id"] == "gcs-b"


def test_inputs_land_only_in_the_owners_store(
    pair: tuple[RunningDaemon, RunningDaemon], via_a: Callable[[str], Client]
) -> None:
    a, b = (r.daemon.store for r in pair)
    via_a("bravo").put(
        "nofly",
        "only-b",
        b'{"type": "Feature", "geometry": {"type": "Point", "coordinates": '
        b'[-80.577, 37.197]}, "properties": {"radius_m": 10}}',
    )
    assert b.payload("bravo", "nofly", "only-b") is not None
    assert a.inputs("bravo") == [] and a.payload("bravo", "nofly", "only-b") is None


def test_an_incident_nobody_owns_is_refused_by_every_daemon(via_a: Callable[[str], Client]) -> None:
    c = via_a("zulu")
    replies = list(c.session.get("sar/zulu/status", timeout=5.0))
    assert len(replies) == 2 and all(r.err is not None for r in replies)  # one refusal from each daemon
    with pytest.raises(RequestError) as info:
        c.status()
    assert info.value.code == Code.UNKNOWN_INCIDENT


def test_a_second_owner_of_an_incident_refuses_to_start(
    pair: tuple[RunningDaemon, RunningDaemon], tmp_path: Path
) -> None:
    ep = pair[0].daemon.app.zenoh.listen[0]
    rival = daemon_app(tmp_path, ("bravo", "charlie"), connect=(ep,), daemon_id="gcs-c")
    with pytest.raises(ServiceStartError, match="'bravo' is already served by daemon 'gcs-b'"):
        RunningDaemon(Daemon(rival))


@needs_planner
def test_plans_for_two_incidents_run_on_two_daemons_at_once(
    via_a: Callable[[str], Client], paper_items: list[PutItem]
) -> None:
    clients = {"alpha": via_a("alpha"), "bravo": via_a("bravo")}
    for c in clients.values():
        wait_until(lambda c=c: c.status()["ready"], 20.0)
    events: list[tuple[float, dict[str, Any]]] = []
    sub = clients["alpha"].session.declare_subscriber(
        "sar/*/plan/progress", lambda s: events.append((time.monotonic(), json.loads(s.payload.to_bytes())))
    )
    results: dict[str, Any] = {}

    def plan(incident: str) -> None:
        results[incident] = clients[incident].plan(time_limit_s=2.0, seed=5, timeout_s=180.0)

    threads = [threading.Thread(target=plan, args=(i,)) for i in clients]
    for t in threads:
        t.start()
    wait_until(lambda: any(e["incident"] == "bravo" and e["state"] == "running" for _, e in events), 60.0)
    with pytest.raises(RequestError) as info:  # daemon B rejects a second plan while one runs (policy reject)
        clients["bravo"].plan(time_limit_s=1.0)
    assert info.value.code == Code.BUSY and info.value.body["running_plan_id"]
    for t in threads:
        t.join(180.0)
    sub.undeclare()
    assert results["alpha"]["properties"]["daemon_id"] == "gcs-a"
    assert results["bravo"]["properties"]["daemon_id"] == "gcs-b"

    def interval(incident: str) -> tuple[float, float]:
        times = [t for t, e in events if e["incident"] == incident and e["state"] in ("running", "done")]
        return min(times), max(times)

    (a0, a1), (b0, b1) = interval("alpha"), interval("bravo")
    assert a0 < b1 and b0 < a1  # the two daemons were planning at the same time
