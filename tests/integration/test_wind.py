"""The wind and the airframe limits over Zenoh: acknowledged, refused with their field, shown in ``status``, and
flown by the next plan (a head wind makes the same path slower); a wind change replans like any input."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gcs.service.client import Client, PutItem
from gcs.service.daemon import Daemon
from gcs.service.embedded import RunningDaemon
from gcs.service.protocol import Code
from planner.flight import Wind
from tests.gcs.service.fake_planners import FirstUavPlanner
from tests.integration.conftest import daemon_app, endpoint, needs_planner, wait_until

HEAD_WIND = b'{"speed_m_s": 5.0, "from_deg": 0.0}'  # from the north: uav1 flies north, to the far edge
FAR_EDGE_ENU_M = np.array([200.0, 390.0])  # uav1's recovery point in these tests (paper.toml recovers at launch)


def _recovered_at_far_edge(items: list[PutItem], paper_origin: tuple[float, float]) -> list[PutItem]:
    from gcs.geo.geodetic import LocalFrame
    from planner.scenario import GeoOrigin

    lonlat = LocalFrame(GeoOrigin(*paper_origin)).to_wgs84_deg(FAR_EDGE_ENU_M[None])[0].tolist()
    return _with_limits(items, "uav1", recovery=lonlat)


def _with_limits(items: list[PutItem], uav_id: str, **limits: Any) -> list[PutItem]:
    out = []
    for item in items:
        if item.kind == "fleet" and item.item_id == uav_id:
            item = PutItem("fleet", uav_id, json.dumps({**json.loads(item.payload), **limits}).encode())
        out.append(item)
    return out


def _uav_path(document: dict[str, Any], uav_id: str) -> dict[str, Any]:
    (feature,) = [
        f for f in document["features"] if f["properties"]["kind"] == "uav_path" and f["properties"]["uav_id"] == uav_id
    ]
    return feature


@needs_planner
def test_a_head_wind_put_over_zenoh_makes_the_next_plan_of_the_same_path_slower(
    tmp_path: Path, open_client: Callable[..., Client], paper_items: list[PutItem]
) -> None:
    app = daemon_app(tmp_path, ("alpha",), listen=endpoint())
    with RunningDaemon(Daemon(app)) as running:
        c = open_client(app, "alpha")
        origin = (app.scenario.origin.lat_deg, app.scenario.origin.lon_deg)
        items = _with_limits(paper_items, "uav1", max_climb_m_s=2.5, min_separation_m=40.0)
        items = _recovered_at_far_edge(items, origin)  # so that its RRT* path flies somewhere
        assert all(a["ok"] for a in c.put_many(items))
        reg = json.loads(next(i.payload for i in paper_items if i.kind == "fleet"))
        refused = c.put_many(
            [
                PutItem("fleet", "uav9", json.dumps({**reg, "max_descent_m_s": 0.0}).encode()),
                PutItem("wind", "wind", b'{"speed_m_s": -2.0, "from_deg": 0.0}'),
                PutItem("wind", "wind", b'{"speed_m_s": 1e999, "from_deg": 0.0}'),
                PutItem("wind", "wind", b'{"speed_m_s": 2.0}'),
                PutItem("wind", "wind", b'{"speed_m_s": 2.0, "from_deg": 0.0, "gust_m_s": 8.0}'),
            ],
            raise_on_error=False,
        )
        fields = ["max_descent_m_s", "speed_m_s", "speed_m_s", "from_deg", "gust_m_s"]
        expected = [(False, Code.INVALID_VALUE, f) for f in fields]
        assert [(a["ok"], a["code"], a.get("field")) for a in refused] == expected
        assert all(a["message"] for a in refused) and refused[1]["kind"] == "wind" and refused[1]["id"] == "wind"
        store = running.daemon.store
        assert store.payload("alpha", "wind", "wind") is None and store.payload("alpha", "fleet", "uav9") is None
        status = c.status()
        assert status["wind"] == {"speed_m_s": 0.0, "from_deg": 0.0, "source": "config", "updated_utc": None}
        limits = next(v for v in status["fleet"] if v["uav_id"] == "uav1")["limits"]
        assert (limits["max_climb_m_s"], limits["min_separation_m"], limits["max_descent_m_s"]) == (2.5, 40.0, 2.0)

        request = {"uav_ids": ["uav1"], "method": "rrt_star", "seed": 3, "timeout_s": 120.0}
        calm = c.plan(**request)
        ack = c.put("wind", "wind", HEAD_WIND)
        assert ack["ok"] and ack["revision"] == status["revision"] + 1
        assert store.payload("alpha", "wind", "wind") == HEAD_WIND  # durable before the ack
        status = c.status()
        assert status["wind"]["speed_m_s"] == 5.0 and status["wind"]["source"] == "put"
        assert status["wind"]["updated_utc"]
        windy = c.plan(**request)

        assert calm["properties"]["wind"] == {"speed_m_s": 0.0, "from_deg": 0.0}
        assert windy["properties"]["wind"] == {"speed_m_s": 5.0, "from_deg": 0.0}
        before, after = _uav_path(calm, "uav1"), _uav_path(windy, "uav1")
        assert after["geometry"] == before["geometry"]  # the same path (same seed, same inputs but the wind) ...
        p0, p1 = before["properties"], after["properties"]
        assert p1["sortie_time_s"] > p0["sortie_time_s"] + 30.0  # ... flown slower against the wind
        assert p1["times_s"][-1] > p0["times_s"][-1] + 30.0 and p1["times_s"][0] == p0["times_s"][0]  # same climb
        for p in (p0, p1):
            assert p["endurance_s"] == 1200.0 and p["reserve_s"] == pytest.approx(240.0)  # [uav] reserve_fraction
            assert p["sortie_time_s"] <= p["endurance_s"] - p["reserve_s"]
            assert p["limits"]["max_climb_m_s"] == 2.5 and p["limits"]["min_separation_m"] == 40.0
            assert p["launch"] == before["geometry"]["coordinates"][0][:2]
            assert p["recovery"] == before["geometry"]["coordinates"][-1][:2]
        assert np.all(np.diff(p1["times_s"]) > 0)

        deleted = c.delete("wind", "wind")
        assert deleted["deleted"] and c.status()["wind"]["source"] == "config"


def test_a_wind_change_replans_automatically_in_the_new_wind(
    tmp_path: Path, open_client: Callable[..., Client], paper_items: list[PutItem]
) -> None:
    app = daemon_app(tmp_path, ("alpha",), listen=endpoint(), auto_plan=True, auto_plan_debounce_s=0.2)
    fake = FirstUavPlanner(app)
    with RunningDaemon(Daemon(app, planner_factory=lambda: fake)):
        c = open_client(app, "alpha")
        assert all(a["ok"] for a in c.put_many(paper_items))
        wait_until(lambda: len(c.status()["plans"]) == 1, 60.0)
        assert fake.calls[0][0].scenario.wind == Wind()
        assert c.put("wind", "wind", HEAD_WIND)["ok"]
        wait_until(lambda: len(c.status()["plans"]) == 2, 60.0)
        (inputs, _), (again, _) = fake.calls
        assert again.scenario.wind == Wind(5.0, 0.0)
        budget = {u.uav_id: u.path_length_budget_m for u in inputs.scenario.uav_team.uavs}
        assert again.scenario.uav_team.uavs[0].path_length_budget_m < budget["uav1"]  # less path in the air time
