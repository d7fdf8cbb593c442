"""Tracks and clues over a real Zenoh session on loopback: a track put in two halves is one track, a GPX track is
accepted, bad ones are refused naming their field, clues are shown in ``status``, both can be deleted, and
neither replans (the plan does not use them yet)."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

from gcs.service.client import Client, PutItem
from gcs.service.daemon import Daemon
from gcs.service.embedded import RunningDaemon
from gcs.service.protocol import Code
from tests.gcs.service.fake_planners import FirstUavPlanner
from tests.gcs.service.test_tracks import GPX, T0, clue, track
from tests.integration.conftest import daemon_app, endpoint, wait_until


def _json(doc: object) -> bytes:
    return json.dumps(doc).encode()


def test_tracks_and_clues_over_zenoh(tmp_path: Path, open_client: Callable[..., Client]) -> None:
    app = daemon_app(tmp_path, ("alpha",), listen=endpoint())
    with RunningDaemon(Daemon(app)) as running:
        c = open_client(app, "alpha")
        second = track(4, 3)  # minutes 3..6; the first half is minutes 0..3 (minute 3 in both)
        first = c.put("tracks", "team3", _json(track(4, 0)))
        assert first["ok"] and first["vertices"] == 4 and first["added"] == 4
        ack = c.put("tracks", "team3", _json(second))
        assert ack["ok"] and ack["vertices"] == 7 and ack["added"] == 3
        assert c.put("tracks", "gpx1", GPX % b"uav")["ok"]  # GPX bytes, sent as application/gpx+xml
        assert c.put("clues", "boot", _json(clue(kind="footprint", confidence=0.8)))["ok"]

        bad_kind = track(2, 10, kind="uav")
        decreasing = track(3, 20)
        decreasing["properties"]["times_utc"].reverse()
        short = track(3, 30)
        short["properties"]["times_utc"].pop()
        non_finite = _json(track(2, 40)).replace(b"541.0", b"1e999", 1)
        other_kind = track(2, 50, kind="dog")
        refused = c.put_many(
            [
                PutItem("tracks", "team3", _json(bad_kind)),
                PutItem("tracks", "t2", _json(decreasing)),
                PutItem("tracks", "t3", _json(short)),
                PutItem("tracks", "t4", non_finite),
                PutItem("tracks", "t5", _json(other_kind)),
                PutItem("clues", "c2", _json(clue(confidence=1.5))),
                PutItem("tracks", "t6", (GPX % b"").replace(b'lat="47.391"', b'lat="95"')),
            ],
            raise_on_error=False,
        )
        assert [(a["ok"], a.get("code"), a.get("field")) for a in refused] == [
            (False, Code.INVALID_VALUE, "properties.kind"),
            (False, Code.INVALID_VALUE, "properties.times_utc[1]"),
            (False, Code.INVALID_VALUE, "properties.times_utc"),
            (False, Code.INVALID_VALUE, "geometry.coordinates[1][2]"),
            (False, Code.INVALID_VALUE, "properties.kind"),
            (False, Code.INVALID_VALUE, "properties.confidence"),
            (False, Code.INVALID_VALUE, "trk[0]/trkseg[0]/trkpt[1]"),
        ]

        status = c.status()
        assert status["counts"]["tracks"] == 2 and status["counts"]["clues"] == 1
        gpx1, team3 = status["tracks"]
        assert (gpx1["track_id"], gpx1["kind"], gpx1["vertices"]) == ("gpx1", "uav", 2)
        assert gpx1["detection"] == {"camera_fov_deg": app.scenario.uav_team.camera_fov_deg}
        assert (team3["track_id"], team3["kind"], team3["vertices"]) == ("team3", "searcher", 7)
        assert (team3["first_utc"], team3["last_utc"]) == (T0, "2026-05-01T10:06:00Z")
        assert team3["detection"] == {"radius_m": 10.0, "p": 0.7}
        (boot,) = status["clues"]
        assert (boot["clue_id"], boot["kind"], boot["time_utc"], boot["confidence"], boot["sigma_m"]) == (
            "boot", "footprint", T0, 0.8, 100.0,
        )  # fmt: skip

        held = running.daemon.incidents.states["alpha"].tracks["team3"]
        times = [v[0] for v in held.vertices]
        assert times == sorted(times) and len(set(times)) == 7  # one track, in time order, the repeat dropped
        stored = json.loads(running.daemon.store.payload("alpha", "tracks", "team3") or b"{}")
        assert len(stored["geometry"]["coordinates"]) == 7 and stored["properties"]["times_utc"][0] == T0

        assert c.delete("tracks", "gpx1")["deleted"] and c.delete("clues", "boot")["deleted"]
        status = c.status()
        assert [t["track_id"] for t in status["tracks"]] == ["team3"] and status["clues"] == []


def test_what_happened_neither_re_prepares_nor_replans(
    tmp_path: Path, open_client: Callable[..., Client], paper_items: list[PutItem]
) -> None:
    app = daemon_app(tmp_path, ("alpha",), listen=endpoint(), auto_plan=True, auto_plan_debounce_s=0.2)
    fake = FirstUavPlanner(app)
    with RunningDaemon(Daemon(app, planner_factory=lambda: fake)):
        c = open_client(app, "alpha")
        assert all(a["ok"] for a in c.put_many(paper_items))
        wait_until(lambda: len(c.status()["plans"]) == 1, 60.0)
        assert c.put("tracks", "team3", _json(track(4, 0)))["ok"] and c.put("clues", "boot", _json(clue()))["ok"]
        time.sleep(1.0)  # five debounce periods
        assert len(c.status()["plans"]) == 1 and len(fake.calls) == 1
        assert c.status()["counts"]["tracks"] == 1
        assert c.put("wind", "wind", b'{"speed_m_s": 3.0, "from_deg": 90.0}')["ok"]  # an input that does replan
        wait_until(lambda: len(c.status()["plans"]) == 2, 60.0)
