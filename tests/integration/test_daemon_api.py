"""The daemon's Zenoh API end to end: acknowledged ingest, status, refusals, unknown incidents, plans."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest

from gcs.service.client import Client, PutItem, RequestError
from gcs.service.daemon import Daemon
from gcs.service.embedded import RunningDaemon
from gcs.service.protocol import Code
from gcs.service.scenario_inputs import sector_feature
from tests.gcs.service.helpers import encode, sector, square
from tests.integration.conftest import daemon_app, endpoint, needs_planner, wait_until

INCIDENTS = ("alpha", "bravo", "charlie", "delta")


@pytest.fixture(scope="module")
def daemon(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RunningDaemon]:
    app = daemon_app(
        tmp_path_factory.mktemp("data"), INCIDENTS, listen=endpoint(), limits={"max_payload_bytes": 262144}
    )
    with RunningDaemon(Daemon(app)) as running:
        yield running


@pytest.fixture
def client(daemon: RunningDaemon, open_client: Callable[..., Client]) -> Callable[[str], Client]:
    return lambda incident: open_client(daemon.daemon.app, incident)


def test_inputs_are_stored_before_they_are_acknowledged(
    daemon: RunningDaemon, client: Callable[[str], Client], paper_items: list[PutItem]
) -> None:
    c = client("alpha")
    acks = c.put_many(paper_items)
    assert [a["ok"] for a in acks] == [True] * len(paper_items)
    assert [a["revision"] for a in acks] == list(range(1, len(paper_items) + 1))  # in put order, one each
    store = daemon.daemon.store
    for item, ack in zip(paper_items, acks, strict=True):
        assert ack["id"] == item.item_id and ack["request_id"]
        assert store.payload("alpha", item.kind, item.item_id) == item.payload  # durable before the ack
    status = wait_until(lambda: (s := c.status())["terrain"] and s["terrain"]["revision"] == s["revision"] and s)
    assert status["ready"] and status["missing"] == [] and status["problem"] is None
    assert [s["sector_id"] for s in status["sectors"]] == ["A", "B"]
    (tile,) = status["tiles"]
    assert tile["tile_id"] == "terrain" and tile["area_coverage_fraction"] == 1.0 and tile["valid_fraction"] == 1.0
    assert status["terrain"]["grid"]["n_x"] == 40 and status["terrain"]["coverage_fraction"] == 1.0
    assert [v["uav_id"] for v in status["fleet"]] == ["uav1", "uav2", "uav3"]
    assert {v["link"]["state"] for v in status["fleet"]} == {"unknown"}  # nothing uploaded yet
    assert status["lkp"]["position"] and [z["zone_id"] for z in status["nofly"]] == ["mast", "powerline-pylon"]


def bad_inputs(tile: bytes) -> list[tuple[PutItem, str, str | None]]:
    far = square(lon0=9.5, lat0=46.0)
    crossing = [[-80.578, 37.1962], [-80.575, 37.199], [-80.575, 37.1962], [-80.578, 37.199], [-80.578, 37.1962]]
    return [
        (PutItem("sectors", "m1", b'{"type": "Feature", "geometry": '), Code.MALFORMED, None),
        (
            PutItem("sectors", "m2", encode({"type": "Feature", "geometry": {"type": "Point", "coordinates": [0, 0]}})),
            Code.INVALID_GEOJSON,
            "geometry.type",
        ),
        (
            PutItem(
                "sectors",
                "m3",
                encode(sector(ring=[[-80.578, 91.0], [-80.575, 37.2], [-80.57, 37.19], [-80.578, 91.0]])),
            ),
            Code.INVALID_VALUE,
            "geometry.coordinates[0][0][1]",
        ),
        (
            PutItem(
                "sectors", "m4", b'{"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [[[NaN, 0]]]}}'
            ),
            Code.MALFORMED,
            None,
        ),
        (
            PutItem(
                "sectors", "m5", encode(sector(ring=crossing, entry=[-80.5775, 37.1965], exit=[-80.5755, 37.1965]))
            ),
            Code.INVALID_GEOMETRY,
            "geometry.coordinates",
        ),
        (PutItem("sectors", "m6", encode(sector(ring=far))), Code.OUTSIDE_TERRAIN, "geometry.coordinates"),
        (PutItem("dem", "m7", b"II*\x00" + bytes(5000)), Code.INVALID_DEM, None),
        (PutItem("dem", "m8", tile[: len(tile) // 2]), Code.INVALID_DEM, None),
        (PutItem("dem", "m9", b"II*\x00" + bytes(300_000)), Code.PAYLOAD_TOO_LARGE, None),
        (
            PutItem("fleet", "m10", encode({"connection_url": "udpin://0.0.0.0:1", "system_id": 1, "autopilot": "x"})),
            Code.INVALID_VALUE,
            "autopilot",
        ),
        (
            PutItem(
                "nofly",
                "m 11",
                encode(
                    {
                        "type": "Feature",
                        "geometry": {"type": "Point", "coordinates": [0, 0]},
                        "properties": {"radius_m": 5},
                    }
                ),
            ),
            Code.INVALID_KEY,
            "nofly id",
        ),
    ]


def test_every_bad_input_is_refused_while_valid_ones_in_between_succeed(
    client: Callable[[str], Client], paper_items: list[PutItem], daemon: RunningDaemon
) -> None:
    c = client("bravo")
    tile = paper_items[0]
    assert c.put(tile.kind, tile.item_id, tile.payload)["ok"]
    valid = [
        PutItem("sectors", "A", encode(sector_feature(daemon.daemon.app.scenario, 0))),
        PutItem("sectors", "B", encode(sector_feature(daemon.daemon.app.scenario, 1))),
    ]
    cases = bad_inputs(tile.payload)
    batch = [cases[0][0], valid[0], *[case[0] for case in cases[1:]], valid[1]]
    acks = {a["id"]: a for a in c.put_many(batch, raise_on_error=False)}
    assert acks["A"]["ok"] and acks["B"]["ok"]
    for item, code, field in cases:
        ack = acks[item.item_id]
        assert not ack["ok"] and ack["code"] == code and ack.get("field") == field, ack
        assert ack["message"] and ack["kind"] == item.kind
    status = c.status()
    assert [s["sector_id"] for s in status["sectors"]] == ["A", "B"] and [t["tile_id"] for t in status["tiles"]] == [
        "terrain"
    ]
    assert status["revision"] == 3  # the tile and two sectors: nothing of the refused inputs was stored
    stored = {(i.kind, i.item_id) for i in daemon.daemon.store.inputs("bravo")}
    assert stored == {("dem", "terrain"), ("sectors", "A"), ("sectors", "B")}


def test_bad_requests_get_error_replies_and_the_daemon_keeps_serving(client: Callable[[str], Client]) -> None:
    c = client("charlie")
    for name, body, code, field in (
        ("plan", {"seed": -3}, Code.INVALID_REQUEST, "seed"),
        ("plan", {"colour": "red"}, Code.INVALID_REQUEST, "colour"),
        ("upload", {}, Code.INVALID_REQUEST, "plan_id"),
        ("upload", {"plan_id": "p-none"}, Code.UNKNOWN_PLAN, "plan_id"),
        ("mission/uav1", {}, Code.UNKNOWN_PLAN, "plan_id"),
    ):
        with pytest.raises(RequestError) as info:
            c.request(name, body=body)
        assert (info.value.code, info.value.field) == (code, field)
    for payload, code in ((b"{oops", Code.MALFORMED), (b" " * 300_000, Code.PAYLOAD_TOO_LARGE)):
        replies = list(c.session.get("sar/charlie/plan", payload=payload, timeout=5.0))
        assert len(replies) == 1 and json.loads(replies[0].err.payload.to_bytes())["code"] == code
    c.session.put("sar/*/lkp", b"{}")  # a wildcard put cannot be acknowledged: ignored, and nothing breaks
    with pytest.raises(RequestError) as info:
        c.plan(time_limit_s=1.0)
    assert info.value.code == Code.NOT_READY and "lkp, dem, fleet" in str(info.value)
    assert c.status()["incident"] == "charlie"


def test_unknown_incidents_are_refused_clearly(client: Callable[[str], Client]) -> None:
    c = client("zulu")
    with pytest.raises(RequestError) as info:
        c.status()
    assert info.value.code == Code.UNKNOWN_INCIDENT and "zulu" in str(info.value)
    ack = c.put_many([PutItem("lkp", "lkp", b"{}")], raise_on_error=False)[0]
    assert not ack["ok"] and ack["code"] == Code.UNKNOWN_INCIDENT


def test_delete_removes_an_input(client: Callable[[str], Client], paper_items: list[PutItem]) -> None:
    c = client("delta")
    nofly = next(i for i in paper_items if i.kind == "nofly")
    assert c.put(nofly.kind, nofly.item_id, nofly.payload)["ok"]
    assert c.delete("nofly", nofly.item_id)["deleted"] is True
    assert c.status()["nofly"] == []
    assert c.delete("nofly", nofly.item_id)["deleted"] is False


def test_wildcard_status_and_liveliness(daemon: RunningDaemon, client: Callable[[str], Client]) -> None:
    c = client("alpha")
    keys = sorted(str(r.ok.key_expr) for r in c.session.get("sar/*/status", timeout=5.0) if r.ok)
    assert keys == [f"sar/{i}/status" for i in sorted(INCIDENTS)]
    tokens = {str(r.ok.key_expr) for r in c.session.liveliness().get("sar/**", timeout=2.0) if r.ok}
    assert "sar/daemon/d1" in tokens and {f"sar/{i}/daemon/d1" for i in INCIDENTS} <= tokens


@needs_planner
def test_plan_while_status_and_ingest_stay_responsive(
    daemon: RunningDaemon, client: Callable[[str], Client], paper_items: list[PutItem]
) -> None:
    """Two plans for one incident are queued, never interleaved; status and puts answer while they run."""
    c = client("alpha")
    if not c.status()["ready"]:
        c.put_many(paper_items)
    with pytest.raises(RequestError) as info:  # the planner's own request validation
        c.plan(method="magic")
    assert (info.value.code, info.value.field) == (Code.INVALID_REQUEST, "method")
    progress: list[dict[str, Any]] = []
    sub = c.session.declare_subscriber(
        "sar/alpha/plan/progress", lambda s: progress.append(json.loads(s.payload.to_bytes()))
    )
    results: dict[str, Any] = {}

    def plan(name: str, seed: int) -> None:
        try:
            results[name] = c.plan(time_limit_s=2.0, seed=seed, timeout_s=120.0)
        except Exception as exc:  # surfaced by the asserts below
            results[name] = exc

    threads = [threading.Thread(target=plan, args=(n, s)) for n, s in (("first", 1), ("second", 2))]
    threads[0].start()
    wait_until(lambda: any(p["state"] == "running" for p in progress), 20.0)
    threads[1].start()
    latencies, queued_seen = [], False
    while threads[0].is_alive():
        t0 = time.perf_counter()
        status = c.status()
        latencies.append(time.perf_counter() - t0)
        queued_seen |= bool(status["planning"]["queued"])
        time.sleep(0.05)
    ack = c.put("nofly", "late-zone", next(i for i in paper_items if i.kind == "nofly").payload)
    for t in threads:
        t.join(120.0)
    sub.undeclare()
    assert ack["ok"] and queued_seen and np.median(latencies) < 0.25
    first, second = results["first"], results["second"]
    assert isinstance(first, dict) and isinstance(second, dict), results
    ids = [first["properties"]["plan_id"], second["properties"]["plan_id"]]
    order = [(p["plan_id"], p["state"]) for p in progress if p["state"] in ("running", "done") and p["plan_id"] in ids]
    first_done = order.index((ids[0], "done"))
    assert all(pid == ids[0] for pid, _ in order[:first_done])  # the second ran only after the first was done
    assert {f["properties"]["uav_id"] for f in first["features"] if f["properties"]["kind"] == "uav_path"} == {
        "uav1",
        "uav2",
        "uav3",
    }
    listed = [p["plan_id"] for p in c.status()["plans"]]
    assert ids[0] in listed and ids[1] in listed
    assert daemon.daemon.store.plan_document(ids[0])["properties"]["plan_id"] == ids[0]
    check_missions(c, ids[1], first)


def check_missions(c: Client, latest: str, plan: dict[str, Any]) -> None:
    """``mission/<uav_id>``: the stored plan converted for each vehicle's flavour."""
    w, s, e, n = c.status()["tiles"][0]["bounds_lonlat"]
    zones = sum(1 for f in plan["features"] if f["properties"]["kind"] == "no_fly")
    for uav_id, autopilot in (("uav1", "px4"), ("uav2", "ardupilot")):
        m = c.mission(uav_id, plan["properties"]["plan_id"])
        assert (m["uav_id"], m["autopilot"], m["plan_id"]) == (uav_id, autopilot, plan["properties"]["plan_id"])
        items = m["mission"]
        assert [i["seq"] for i in items] == list(range(len(items))) and sum(i["current"] for i in items) == 1
        commands = [i["command"] for i in items]
        assert 22 in commands and commands.count(16) >= 2  # NAV_TAKEOFF and waypoints
        if autopilot == "ardupilot":
            assert items[0]["command"] == 16 and items[0]["seq"] == 0 and items[1]["current"] == 1  # home first
        for i in items:
            if i["command"] in (16, 22):
                assert w - 1e-4 <= i["y"] / 1e7 <= e + 1e-4 and s - 1e-4 <= i["x"] / 1e7 <= n + 1e-4
        assert sum(1 for f in m["fence"] if f["command"] == 5004) == zones  # one exclusion circle per zone
    assert c.mission("uav3")["plan_id"] == latest  # "latest" by default
    with pytest.raises(RequestError) as info:
        c.mission("uav9")
    assert info.value.code == Code.UNKNOWN_UAV
