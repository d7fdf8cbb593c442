"""The live map's HTTP API against a real daemon on loopback: layers, overlays, events, auth, plan and upload."""

from __future__ import annotations

import contextlib
import json
import socket
import statistics
import threading
import time
from collections.abc import Callable
from http.client import HTTPConnection
from typing import Any
from urllib.parse import urlparse

import pytest

from gcs.service.client import Client, PutItem
from tests.integration.conftest import needs_planner, wait_until
from tests.web.conftest import INCIDENT, OPERATOR, VIEWER, Served, get_json, http

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


class EventReader:
    """Reads a server-sent event stream in a thread; ``events`` is ``[(arrival monotonic s, kind, data)]``."""

    def __init__(self, url: str) -> None:
        u = urlparse(url)
        self.conn = HTTPConnection(u.hostname, u.port, timeout=30)
        self.conn.request("GET", u.path)
        self.response = self.conn.getresponse()
        self._sock = self.conn.sock
        self.events: list[tuple[float, str, dict[str, Any]]] = []
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        kind = ""
        try:
            for raw in self.response:
                line = raw.decode().rstrip("\n")
                if line.startswith("event: "):
                    kind = line[7:]
                elif line.startswith("data: "):
                    self.events.append((time.monotonic(), kind, json.loads(line[6:])))
        except Exception:  # closed under the reader: the stream is over
            return

    def first(self, kind: str, since: float, where: Callable[[dict[str, Any]], bool] = lambda d: True) -> Any:
        return next(((t, d) for t, k, d in self.events if k == kind and t >= since and where(d)), None)

    def close(self) -> None:
        with contextlib.suppress(OSError):  # wakes the reader at once (a plain close waits for its read)
            self._sock.shutdown(socket.SHUT_RDWR)
        self.conn.close()


@pytest.fixture(scope="module")
def loaded(served: Served, client_of: Callable[[Served], Client], paper_inputs: list[PutItem]) -> Client:
    client = client_of(served)
    client.put_many(paper_inputs)
    wait_until(lambda: (s := client.status())["ready"] and s, timeout_s=20.0)
    return client


def features(doc: dict[str, Any], layer: str) -> list[dict[str, Any]]:
    return [f for f in doc["features"] if f["properties"]["layer"] == layer]


def test_the_page_loads_with_its_vendored_map_library(served: Served) -> None:
    status, headers, body = http(served.url + "/")
    assert status == 200 and b"/static/vendor/leaflet/leaflet.js" in body
    status, headers, js = http(served.url + "/static/vendor/leaflet/leaflet.js")
    assert status == 200 and b"Leaflet" in js[:2000]
    assert get_json(served.url + "/api/incidents")["incidents"] == [INCIDENT]


def test_layers_show_the_inputs_the_daemon_holds(served: Served, loaded: Client) -> None:
    doc = get_json(f"{served.url}/api/{INCIDENT}/layers")
    status = loaded.status()
    assert doc["properties"]["revision"] == status["revision"]
    sectors = features(doc, "sector")
    assert [f["properties"]["sector_id"] for f in sectors] == [s["sector_id"] for s in status["sectors"]] == ["A", "B"]
    for f, s in zip(sectors, status["sectors"], strict=True):
        ring = f["geometry"]["coordinates"][0]
        assert ring[0] == ring[-1]
        lons, lats = [p[0] for p in ring], [p[1] for p in ring]
        assert [min(lons), min(lats), max(lons), max(lats)] == pytest.approx(s["bounds_lonlat"])
    nofly = {f["properties"]["zone_id"]: f for f in features(doc, "nofly")}
    assert {z["zone_id"]: z["radius_m"] for z in status["nofly"]} == {
        k: f["properties"]["radius_m"] for k, f in nofly.items()
    }
    (lkp,) = features(doc, "lkp")
    assert lkp["geometry"]["coordinates"] == status["lkp"]["position"]
    vehicles = features(doc, "vehicle")
    assert sorted(v["properties"]["uav_id"] for v in vehicles) == ["uav1", "uav2", "uav3"]
    assert {v["properties"]["link"]["state"] for v in vehicles} <= {"unknown", "down"}


def test_the_hillshade_covers_the_incident_and_the_belief_waits_for_a_plan(served: Served, loaded: Client) -> None:
    if served.daemon.incidents.plans[INCIDENT]:
        pytest.skip("a plan exists already (test order)")
    o = get_json(f"{served.url}/api/{INCIDENT}/overlays")
    assert o["hillshade"]["available"] and not o["belief"]["available"]
    assert "no plan" in o["belief"]["note"]
    (south, west), (north, east) = o["hillshade"]["bounds"]
    for s in loaded.status()["sectors"]:
        lo_lon, lo_lat, hi_lon, hi_lat = s["bounds_lonlat"]
        eps = 1e-6  # degrees (~0.1 m): the paper's sectors reach the grid's edge
        assert west - eps <= lo_lon and hi_lon <= east + eps and south - eps <= lo_lat and hi_lat <= north + eps
    status, headers, png = http(served.url + o["hillshade"]["url"])
    assert status == 200 and headers["content-type"] == "image/png" and png.startswith(PNG_MAGIC)
    assert http(f"{served.url}/api/{INCIDENT}/belief.png")[0] == 404


def test_bad_requests_get_the_daemons_errors(served: Served, loaded: Client) -> None:
    status, _, body = http(f"{served.url}/api/nowhere/layers")
    assert status == 404 and json.loads(body)["code"] == "unknown_incident"
    status, _, body = http(f"{served.url}/api/{INCIDENT}/plan", "POST", {"time_limit_s": -1}, auth=OPERATOR)
    err = json.loads(body)
    assert status == 400 and err["code"] == "invalid_request" and err["field"] == "time_limit_s"
    status, _, body = http(f"{served.url}/api/{INCIDENT}/upload", "POST", {"plan_id": "p-none"}, auth=OPERATOR)
    assert status == 404 and json.loads(body)["code"] == "unknown_plan"


def test_plan_and_upload_need_an_operator_of_the_zenoh_acl(served: Served, loaded: Client) -> None:
    url = f"{served.url}/api/{INCIDENT}/plan"
    plans_before = len(served.daemon.incidents.plans[INCIDENT])
    status, headers, body = http(url, "POST", {})
    assert status == 401 and headers.get("www-authenticate", "").startswith("Basic")
    status, headers, body = http(url, "POST", {}, auth=VIEWER)
    assert status == 403 and "not an operator" in json.loads(body)["message"]
    assert http(url, "POST", {}, auth=("operator", "wrong"))[0] == 401
    assert http(f"{served.url}/api/{INCIDENT}/upload", "POST", {}, auth=VIEWER)[0] == 403
    # a cross-site form cannot send JSON without a preflight, which the server never grants
    status, _, _ = http(url, "POST", None, auth=OPERATOR, headers={"Content-Type": "text/plain"})
    assert status == 415
    assert len(served.daemon.incidents.plans[INCIDENT]) == plans_before  # nothing refused was planned


@needs_planner
def test_a_plan_from_the_page_is_stored_drawn_and_pushed(served: Served, loaded: Client) -> None:
    events = EventReader(f"{served.url}/api/{INCIDENT}/events")
    try:
        wait_until(lambda: any(k == "hello" for _, k, _ in events.events))
        t0 = time.monotonic()
        status, _, body = http(f"{served.url}/api/{INCIDENT}/plan", "POST", {"time_limit_s": 1.0}, auth=OPERATOR)
        assert status == 200, body
        reply = json.loads(body)
        plan_id = reply["plan_id"]
        assert served.daemon.incidents.find_plan(INCIDENT, "latest").plan_id == plan_id
        assert loaded.status()["plans"][-1]["plan_id"] == plan_id
        done = wait_until(lambda: events.first("plan", t0, lambda d: d["state"] == "done" and d["plan_id"] == plan_id))
        assert done is not None
        assert events.first("plan", t0, lambda d: d["state"] == "running") is not None  # progress was pushed too
    finally:
        events.close()
    doc = get_json(f"{served.url}/api/{INCIDENT}/layers")
    assert doc["properties"]["plan"]["plan_id"] == plan_id
    paths = features(doc, "uav_path")
    assert sorted(p["properties"]["uav_id"] for p in paths) == sorted(reply["uav_ids"])
    stored = {f["properties"]["uav_id"]: f for f in served.daemon.store.plan_document(plan_id)["features"]
              if f["properties"]["kind"] == "uav_path"}  # fmt: skip
    for p in paths:
        agl, coords = p["properties"]["alt_agl_m"], p["geometry"]["coordinates"]
        full = stored[p["properties"]["uav_id"]]["geometry"]["coordinates"]
        assert len(agl) == len(coords) and coords[0] == full[0][:2] and coords[-1] == full[-1][:2]
        assert len(coords) >= min(len(full), 2 + len(full) // 5) and min(agl) > 0
    assert features(doc, "searcher_path")
    o = get_json(f"{served.url}/api/{INCIDENT}/overlays")
    assert o["belief"]["available"] and plan_id in o["belief"]["legend"]["source"]
    status, _, png = http(served.url + o["belief"]["url"])
    assert status == 200 and png.startswith(PNG_MAGIC)
    curve = get_json(f"{served.url}/api/{INCIDENT}/pos")
    assert curve["available"] and curve["plan_id"] == plan_id
    pos = curve["pos"]
    assert pos[0] == 0.0 and all(b >= a for a, b in zip(pos, pos[1:], strict=False)) and 0.0 < pos[-1] <= 1.0


def test_input_changes_reach_the_page_within_a_second(served: Served, loaded: Client) -> None:
    events = EventReader(f"{served.url}/api/{INCIDENT}/events")
    try:
        wait_until(lambda: any(k == "hello" for _, k, _ in events.events))
        delays = []
        for k in range(3):
            lkp = {"type": "Feature", "geometry": {"type": "Point", "coordinates": loaded.status()["lkp"]["position"]},
                   "properties": {"subject_category": f"probe{k}"}}  # fmt: skip
            t0 = time.monotonic()
            (ack,) = loaded.put_many([PutItem("lkp", "lkp", json.dumps(lkp).encode())])
            got = wait_until(
                lambda r=ack["revision"], t=t0: events.first("inputs", t, lambda d: d["revision"] == r), 5.0
            )
            delays.append(got[0] - t0)
    finally:
        events.close()
    assert max(delays) <= 1.0, delays  # put -> acknowledged -> pushed, all within the target
    doc = get_json(f"{served.url}/api/{INCIDENT}/layers")
    assert features(doc, "lkp")[0]["properties"]["subject_category"] == "probe2"


def test_status_stays_fast_with_pages_open(served: Served, loaded: Client) -> None:
    pages = [EventReader(f"{served.url}/api/{INCIDENT}/events") for _ in range(3)]
    stop = threading.Event()

    def browse() -> None:  # a page refreshing everything, as after each change
        while not stop.is_set():
            for path in ("layers", "overlays", "state", "pos"):
                http(f"{served.url}/api/{INCIDENT}/{path}")

    browser = threading.Thread(target=browse, daemon=True)
    browser.start()
    try:
        times = []
        for _ in range(40):
            t0 = time.perf_counter()
            loaded.status()
            times.append(time.perf_counter() - t0)
    finally:
        stop.set()
        browser.join(10)
        for p in pages:
            p.close()
    # pages never hold the daemon's loop (rendering is in worker threads, seconds of it); the <= 20 ms target is
    # measured by `sar-gcs bench web`, not here (timings on a loaded machine are not a test)
    assert statistics.median(times) < 0.2, statistics.median(times)


def test_followed_vehicles_are_drawn_where_they_are_and_pushed(
    served: Served, loaded: Client, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Where the daemon follows telemetry (``vehicle_states``), the page gets the live position within a second."""
    lon, lat = loaded.status()["lkp"]["position"]
    live: dict[str, dict[str, Any]] = {}
    monkeypatch.setattr(served.daemon, "vehicle_states", lambda incident: dict(live), raising=False)
    events = EventReader(f"{served.url}/api/{INCIDENT}/events")
    try:
        wait_until(lambda: any(k == "hello" for _, k, _ in events.events))
        t0 = time.monotonic()
        live["uav2"] = {"lat_deg": lat, "lon_deg": lon, "alt_rel_m": 41.5, "battery_fraction": 0.8, "link": "up"}
        got = wait_until(lambda: events.first("vehicles", t0), 5.0)
    finally:
        events.close()
    assert got[0] - t0 <= 1.0  # checked every [http] vehicles_interval_s (0.5 s)
    (pushed,) = [v for v in got[1]["vehicles"] if v["uav_id"] == "uav2"]
    assert pushed["position"] == [lon, lat] and pushed["position_source"] == "telemetry"
    vehicles = {
        f["properties"]["uav_id"]: f for f in features(get_json(f"{served.url}/api/{INCIDENT}/layers"), "vehicle")
    }
    assert vehicles["uav2"]["geometry"]["coordinates"] == [lon, lat]
    assert vehicles["uav2"]["properties"]["telemetry"]["alt_rel_m"] == 41.5
    assert vehicles["uav1"]["properties"]["position_source"] == "launch"
