"""Two daemons on one Zenoh network share the work: each serves (and plans) the incidents it owns."""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from gcs.service.client import Client, PutItem, RequestError
from gcs.service.daemon import Daemon, RunningDaemon, ServiceStartError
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
    results: dict[str, Any] = {}
    running: dict[str, bool] = {}

    def plan(incident: str) -> None:
        results[incident] = clients[incident].plan(time_limit_s=3.0, seed=5, timeout_s=120.0)

    threads = [threading.Thread(target=plan, args=(i,)) for i in clients]
    for t in threads:
        t.start()

    def both_running() -> bool:
        for incident, c in clients.items():
            running[incident] = running.get(incident, False) or c.status()["planning"]["running"] is not None
        return all(running.values())

    wait_until(both_running, 60.0)  # both daemons were planning at the same time
    with pytest.raises(RequestError) as info:  # daemon B rejects a second plan while one runs (policy reject)
        clients["bravo"].plan(time_limit_s=1.0)
    assert info.value.code == Code.BUSY
    for t in threads:
        t.join(120.0)
    assert results["alpha"]["properties"]["daemon_id"] == "gcs-a"
    assert results["bravo"]["properties"]["daemon_id"] == "gcs-b"
