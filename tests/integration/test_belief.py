"""The updated belief over a real Zenoh session on loopback: a searcher track lowers the belief where it swept
(as the detection model says) and the next plan flies less there, a clue raises it near the clue, ``status``
shows it and stays fast, the ``belief`` GeoTIFF holds all the mass, ``at_utc`` outside the search is refused, and
``auto_replan`` replans on a clue (and only when on), without waiting for the status belief."""

from __future__ import annotations

import asyncio
import json
import statistics
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rasterio.io import MemoryFile

from gcs.service.belief import OUTSIDE_TAG
from gcs.service.client import Client, PutItem, RequestError
from gcs.service.daemon import Daemon
from gcs.service.embedded import RunningDaemon
from gcs.service.protocol import Code
from gcs.service.times import format_utc, now_us
from planner.belief_update import Searched, belief_grid, update_belief
from planner.geometry import points_in_polygon
from planner.plan import TimedTrack
from tests.gcs.service.fake_planners import FirstUavPlanner
from tests.integration.conftest import daemon_app, endpoint, needs_planner, wait_until

START_S = 900.0  # [scenario] search_start_s of the paper scenario
AT_S = START_S + 1100.0  # the belief and plan time of these tests, since the LKP
RADIUS_M, P = 20.0, 0.9  # the sweeping team's detection
HALF_M = 120.0  # the swept square's half side, about the LKP
# People who soon stop walking (a Weibull mobile time of 10 min), so that a sweep finds those it passes
SETTLING = {"lost_person": {"walkers": 400, "dynamic": {"mobile_time_scale_s": 600.0}}}
# Plans that end by their iteration count, not the clock: the same plan on a loaded machine
STEADY = {"planner": {"time_budget_s": 60.0, "max_iterations": 200}}


def _json(doc: object) -> bytes:
    return json.dumps(doc).encode()


class Incident:
    """The paper scenario with an LKP seen ``lkp_us``; frame and LKP in metres once the daemon has it."""

    def __init__(self, running: RunningDaemon, client: Client, items: list[PutItem]) -> None:
        self.daemon: Daemon = running.daemon
        self.c = client
        self.lkp_us = now_us() - round((START_S + 300.0) * 1e6)  # now is 5 min into the search
        lkp = json.loads(next(i for i in items if i.kind == "lkp").payload)
        lkp["properties"]["time_utc"] = format_utc(self.lkp_us)
        timed = [i if i.kind != "lkp" else PutItem("lkp", "lkp", _json(lkp)) for i in items]
        assert all(a["ok"] for a in client.put_many(timed))
        self.assembly = self.daemon.assembler.assemble(self.daemon.incidents.states["alpha"])
        self.frame = self.assembly.frame
        self.lkp_m = np.asarray(self.assembly.inputs.scenario.lkp_enu_m)

    def utc(self, t_s: float) -> str:
        return format_utc(self.lkp_us + round(t_s * 1e6))

    def lonlat(self, xy: np.ndarray) -> list[list[float]]:
        return [[float(a), float(b)] for a, b in self.frame.to_wgs84_deg(xy)]

    def belief(self, at_s: float = AT_S) -> tuple[np.ndarray, float, Any]:
        sample = self.c.request("belief", {"at_utc": self.utc(at_s)})
        with MemoryFile(sample.payload.to_bytes()) as mem, mem.open() as ds:
            return ds.read(1)[::-1].astype(np.float64), float(ds.tags()[OUTSIDE_TAG]), ds.profile

    def square(self, x0_m: float = -HALF_M) -> np.ndarray:
        h, (x, y) = HALF_M, self.lkp_m
        return np.array([[x + x0_m, y - h], [x + h, y - h], [x + h, y + h], [x + x0_m, y + h]])


def sweep_m(
    centre_m: np.ndarray, speed_m_s: float = 2.0, x0_m: float = -HALF_M, t0_s: float = START_S + 60.0
) -> tuple[np.ndarray, np.ndarray]:
    """A searcher's lawnmower over the square (or its part east of ``x0_m``; lanes 2 radii apart), vertices every
    10 m, from ``t0_s`` on."""
    xs = np.arange(x0_m, HALF_M + 1e-9, 2 * RADIUS_M)
    pts = []
    for k, x in enumerate(xs):
        ys = np.arange(-HALF_M, HALF_M + 1e-9, 10.0)
        pts += [(x, y) for y in (ys if k % 2 == 0 else ys[::-1])]
    xy = np.asarray(pts) + centre_m
    t = t0_s + np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))]) / speed_m_s
    return xy, t


def track_doc(inc: Incident, xy: np.ndarray, t_s: np.ndarray) -> dict[str, Any]:
    return {
        "type": "Feature",
        "geometry": {"type": "LineString", "coordinates": inc.lonlat(xy)},
        "properties": {
            "kind": "searcher",
            "times_utc": [inc.utc(t) for t in t_s],
            "detection": {"radius_m": RADIUS_M, "p": P},
        },
    }


def clue_doc(inc: Incident, xy: np.ndarray, t_s: float, confidence: float = 0.9) -> dict[str, Any]:
    return {
        "type": "Feature",
        "geometry": {"type": "Point", "coordinates": inc.lonlat(xy[None])[0]},
        "properties": {"time_utc": inc.utc(t_s), "kind": "item", "confidence": confidence, "sigma_m": 60.0},
    }


def mass_in(cells: np.ndarray, inc: Incident, polygon: np.ndarray) -> float:
    centres = inc.assembly.inputs.scenario.grid.cell_centres_enu_m()
    return float(cells.ravel()[points_in_polygon(centres, polygon)].sum())


def flown_inside_m(plan: dict[str, Any], inc: Incident, polygon: np.ndarray) -> float:
    total = 0.0
    for f in plan["features"]:
        if f["properties"].get("kind") != "uav_path":
            continue
        lonlat = np.asarray(f["geometry"]["coordinates"])[:, :2]
        xy = inc.frame.to_enu_m(lonlat[:, 0], lonlat[:, 1])
        mid, ds = 0.5 * (xy[1:] + xy[:-1]), np.linalg.norm(np.diff(xy, axis=0), axis=1)
        total += float(ds[points_in_polygon(mid, polygon)].sum())
    return total


@pytest.fixture
def incident(tmp_path: Path, open_client: Callable[..., Client], paper_items: list[PutItem]) -> Any:
    app = daemon_app(tmp_path, ("alpha",), listen=endpoint(), more={**SETTLING, **STEADY})
    with RunningDaemon(Daemon(app)) as running:
        yield Incident(running, open_client(app, "alpha"), paper_items)


def test_a_sweep_lowers_the_belief_there_as_the_detection_model_says(incident: Incident) -> None:
    inc = incident
    before, outside_before, profile = inc.belief()
    assert before.sum() + outside_before == pytest.approx(1.0, abs=1e-9)
    assert profile["crs"] is not None and profile["width"] == inc.assembly.inputs.scenario.grid.n_x
    xy, t = sweep_m(inc.lkp_m)
    assert t[-1] < AT_S
    assert inc.c.put("tracks", "team1", _json(track_doc(inc, xy, t)))["ok"]
    after, outside_after, _ = inc.belief()
    assert after.sum() + outside_after == pytest.approx(1.0, abs=1e-9)

    # the direct computation: the same walkers, the track in metres, the detection the track named
    state = inc.daemon.incidents.states["alpha"]
    walkers = inc.daemon.belief.walkers(state, inc.assembly, AT_S)
    detection = replace(inc.daemon.app.evaluation.detection, searcher_radius_m=RADIUS_M, searcher_p=P)
    searched = Searched((), (TimedTrack(t - START_S, xy, np.zeros(len(t))),), detection, AT_S - START_S)
    direct = update_belief(walkers, searched, START_S, (), 1.0)
    cells, outside = belief_grid(direct, inc.assembly.inputs.scenario.grid, AT_S)
    assert np.allclose(after, cells, atol=1e-9) and outside_after == pytest.approx(outside, abs=1e-9)

    square = inc.square()
    assert mass_in(after, inc, square) < 0.5 * mass_in(before, inc, square)  # p = 0.9 per pass, people settle
    status = wait_until(lambda: (s := inc.c.status())["belief"] and s["belief"]["revision"] == s["revision"] and s)
    b = status["belief"]
    assert 0.0 < b["pos_so_far"] < 1.0 and set(b["poa"]) == {s["sector_id"] for s in status["sectors"]}
    assert sum(b["poa"].values()) + b["outside"] == pytest.approx(1.0, abs=1e-6)
    times = []
    for _ in range(30):
        t0 = time.perf_counter()
        inc.c.status()
        times.append(time.perf_counter() - t0)
    # status reads the cached summary, never waits for a belief computation (seconds); the <= 20 ms target is
    # measured by `sar-gcs bench service`, not here (timings on a loaded machine are not a test)
    assert statistics.median(times) < 0.2


@needs_planner
def test_the_next_plan_flies_less_where_the_ground_was_swept(incident: Incident) -> None:
    inc = incident
    east = inc.square(x0_m=0.0)  # the half of the square east of the LKP
    fields = {"method": "pos", "at_utc": inc.utc(AT_S), "seed": 1, "uav_ids": ["uav1"], "budget_m": 1000}
    first = inc.c.plan(**fields)
    assert first["properties"]["at_utc"] == inc.utc(AT_S)
    xy, t = sweep_m(inc.lkp_m, 5.0, x0_m=0.0, t0_s=AT_S - 240.0)  # a quick team, just before the plan time
    assert inc.c.put("tracks", "team1", _json(track_doc(inc, xy, t)))["ok"]
    second = inc.c.plan(**fields)
    before_m, after_m = flown_inside_m(first, inc, east), flown_inside_m(second, inc, east)
    assert before_m > 100.0 and after_m < 0.85 * before_m  # 169 m -> 130 m as measured


def test_a_clue_raises_the_belief_near_it(incident: Incident) -> None:
    inc = incident
    before, _, _ = inc.belief()
    centres = inc.assembly.inputs.scenario.grid.cell_centres_enu_m()
    off = np.abs(np.linalg.norm(centres - inc.lkp_m, axis=1) - 100.0) < 40.0  # away from the LKP, but held
    at = centres[off][np.argmax(before.ravel()[off])]
    near = np.array([at + [-40, -40], at + [40, -40], at + [40, 40], at + [-40, 40]])
    assert inc.c.put("clues", "shoe", _json(clue_doc(inc, at, START_S + 300.0)))["ok"]
    after, outside, _ = inc.belief()
    assert after.sum() + outside == pytest.approx(1.0, abs=1e-9)
    assert mass_in(after, inc, near) > 1.5 * mass_in(before, inc, near)
    later_clue = clue_doc(inc, at, AT_S + 60.0)  # a clue after the belief time does not count yet
    assert inc.c.put("clues", "shoe", _json(later_clue))["ok"]
    assert np.allclose(inc.belief()[0], before, atol=1e-12)


def test_times_outside_the_search_are_refused(incident: Incident) -> None:
    inc = incident
    for name in ("belief", "plan"):
        with pytest.raises(RequestError) as info:
            inc.c.request(name, {"at_utc": inc.utc(START_S - 1.0)})
        assert (info.value.code, info.value.field) == (Code.INVALID_REQUEST, "at_utc")
        assert "before the search start" in str(info.value)
    with pytest.raises(RequestError) as info:
        inc.c.request("belief", {"at_utc": "yesterday"})
    assert (info.value.code, info.value.field) == (Code.INVALID_REQUEST, "at_utc")


def test_auto_replan_plans_on_a_clue_only_when_on(
    tmp_path: Path, open_client: Callable[..., Client], paper_items: list[PutItem]
) -> None:
    for on in (False, True):
        app = daemon_app(tmp_path / str(on), ("alpha",), listen=endpoint(), auto_replan=on)
        fake = FirstUavPlanner(app)
        with RunningDaemon(Daemon(app, planner_factory=lambda fake=fake: fake)) as running:
            inc = Incident(running, open_client(app, "alpha"), paper_items)
            wait_until(lambda inc=inc: inc.c.status()["belief"] is not None, 30.0)
            assert inc.c.put("clues", "shoe", _json(clue_doc(inc, inc.lkp_m, START_S + 60.0)))["ok"]
            if on:
                wait_until(lambda inc=inc: len(inc.c.status()["plans"]) == 1, 60.0)
                (inputs, request), *_ = fake.calls
                assert request.method == "pos" and inputs.observed is not None and len(inputs.observed.clues) == 1
            else:
                time.sleep(1.0)
                assert inc.c.status()["plans"] == [] and fake.calls == []


def test_a_clue_replans_without_waiting_for_the_status_belief(
    tmp_path: Path, open_client: Callable[..., Client], paper_items: list[PutItem], monkeypatch: pytest.MonkeyPatch
) -> None:
    app = daemon_app(tmp_path, ("alpha",), listen=endpoint(), auto_replan=True)
    fake = FirstUavPlanner(app)
    with RunningDaemon(Daemon(app, planner_factory=lambda: fake)) as running:
        inc = Incident(running, open_client(app, "alpha"), paper_items)
        wait_until(lambda: inc.c.status()["belief"] is not None, 30.0)
        release = threading.Event()
        compute = inc.daemon.belief.compute

        def held(state: Any, at_s: float) -> Any:  # the status belief's refresh, held until the plan was asked
            release.wait(60.0)
            return compute(state, at_s)

        monkeypatch.setattr(inc.daemon.belief, "compute", held)
        try:
            assert inc.c.put("clues", "shoe", _json(clue_doc(inc, inc.lkp_m, START_S + 60.0)))["ok"]
            wait_until(lambda: len(fake.calls) == 1, 30.0)  # the replan started while the refresh waits
            status = inc.c.status()
            assert status["belief"]["revision"] < status["revision"]  # the refresh has not finished
        finally:
            release.set()
        wait_until(lambda: (s := inc.c.status())["belief"]["revision"] == s["revision"], 30.0)
        (inputs, _), *_ = fake.calls
        assert inputs.observed is not None and len(inputs.observed.clues) == 1


def test_a_refresh_that_finishes_late_never_replaces_a_newer_belief(
    incident: Incident, monkeypatch: pytest.MonkeyPatch
) -> None:
    inc = incident
    xy, t = sweep_m(inc.lkp_m)
    assert inc.c.put("tracks", "team1", _json(track_doc(inc, xy, t)))["ok"]
    wait_until(lambda: (s := inc.c.status())["belief"] and s["belief"]["revision"] == s["revision"])
    newest = inc.daemon.beliefs["alpha"]
    stale = replace(newest, revision=newest.revision - 1)  # what a slower refresh of the older inputs returns
    monkeypatch.setattr(inc.daemon.belief, "compute", lambda state, at_s: stale)
    asyncio.run_coroutine_threadsafe(inc.daemon._refresh_belief("alpha"), inc.daemon.loop).result(10.0)
    assert inc.daemon.beliefs["alpha"] is newest
