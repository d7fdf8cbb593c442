"""The daemon follows its vehicles: state on ``sar/<incident>/vehicle/<uav_id>/state`` and flown tracks (real
daemon, real Zenoh, real MAVSDK against flying PX4/ArduPilot mocks over UDP)."""

from __future__ import annotations

import json
import math
import threading
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import zenoh

from gcs.service.client import Client, PutItem
from gcs.service.daemon import Daemon
from gcs.service.embedded import RunningDaemon
from gcs.service.uplink import DefaultUplink
from sitl_mocks.runner import MockRunner
from sitl_mocks.spec import UdpLinkSpec, VehicleSpec
from tests.gcs.uplink_support import free_udp_port
from tests.integration.conftest import (
    CRAFT,
    FAST_UPLINK,
    daemon_app,
    endpoint,
    needs_planner,
    registrations,
    wait_until,
)

TIME_SCALE = 50.0  # simulated seconds per second: a 5-minute sortie in about 6 s (the shortest of a plan may be that)
TELEMETRY = {"publish_interval_s": 0.5, "track_interval_s": 0.1, "track_min_move_m": 2.0, "track_flush_interval_s": 0.5}
EARTH_RADIUS_M = 6_371_000.0
FLAVOURS = {uav_id: flavour for uav_id, _, flavour in CRAFT}
TAKEOFF, RETURN_TO_LAUNCH = 22, 20  # MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_RETURN_TO_LAUNCH


def _mocks(port: int) -> MockRunner:
    return MockRunner(
        [
            (
                VehicleSpec(
                    sysid,
                    flavour,
                    name=uav_id,
                    heartbeat_interval_s=0.25,
                    time_scale=TIME_SCALE,
                    home_lat_deg=37.1963,
                    home_lon_deg=-80.5779,
                    home_alt_amsl_m=600.0,
                ),
                UdpLinkSpec(gcs_port=port),
            )
            for uav_id, sysid, flavour in CRAFT
        ]
    )


class States:
    """Every state sample received, by uav_id, with its arrival time (Zenoh's thread only appends)."""

    def __init__(self) -> None:
        self.by_uav: dict[str, list[tuple[float, dict[str, Any]]]] = defaultdict(list)
        self.lock = threading.Lock()

    def __call__(self, sample: zenoh.Sample) -> None:
        doc = json.loads(sample.payload.to_bytes())
        with self.lock:
            self.by_uav[doc["uav_id"]].append((time.monotonic(), doc))

    def of(self, uav_id: str) -> list[tuple[float, dict[str, Any]]]:
        with self.lock:
            return list(self.by_uav[uav_id])


def _offset_m(a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float]:
    """(east, north) metres of lon/lat ``b`` from ``a``."""
    east_m = math.radians(b[0] - a[0]) * EARTH_RADIUS_M * math.cos(math.radians(a[1]))
    return east_m, math.radians(b[1] - a[1]) * EARTH_RADIUS_M


def _distance_to_path_m(point: tuple[float, float], path: list[tuple[float, float]]) -> float:
    best = math.inf
    for a, b in zip(path, path[1:], strict=False):
        bx, by = _offset_m(a, b)
        px, py = _offset_m(a, point)
        length2 = bx * bx + by * by
        f = 0.0 if length2 == 0 else max(0.0, min(1.0, (px * bx + py * by) / length2))
        best = min(best, math.hypot(px - f * bx, py - f * by))
    return best


def _mission_path(mission: dict[str, Any], home: tuple[float, float], flavour: str) -> list[tuple[float, float]]:
    """Where the vehicle flies: from home (where it stands) to every item with a position (x/y in degE7), in
    order, except ArduPilot's item 0 (the home position, never flown to) and a takeoff's position (a multicopter
    climbs where it stands: the mocks' flight model), and home again at a return-to-launch item."""
    path = [home]
    for item in mission["mission"]:
        if (flavour == "ardupilot" and item["seq"] == 0) or item["command"] == TAKEOFF:
            continue
        if item["command"] == RETURN_TO_LAUNCH:
            path.append(home)
        elif item["x"] or item["y"]:
            path.append((item["y"] * 1e-7, item["x"] * 1e-7))
    return path


@needs_planner
def test_the_daemon_publishes_each_vehicles_state_and_records_its_flown_track(
    tmp_path: Path, open_client: Callable[..., Client], paper_items: list[PutItem]
) -> None:
    port = free_udp_port()
    uplink = {**FAST_UPLINK, "heartbeat_timeout_s": 1.5}
    app = daemon_app(tmp_path, ("alpha",), listen=endpoint(), more={"uplink": uplink}, telemetry=TELEMETRY)
    mocks = _mocks(port).start()
    try:
        with RunningDaemon(Daemon(app)) as running:
            c = open_client(app, "alpha")
            states = States()
            sub = c.session.declare_subscriber("sar/alpha/vehicle/*/state", states)
            assert all(a["ok"] for a in c.put_many(registrations(paper_items, port)))
            plan_id = c.plan(time_limit_s=1.0)["properties"]["plan_id"]
            assert all(r["ok"] for r in c.upload(plan_id, ["uav1", "uav2"], timeout_s=60.0)["results"].values())
            wait_until(lambda: all(states.of(u) for u, _, _ in CRAFT))  # followed before they fly
            prepared = c.status()["terrain"]["revision"]
            uplink_ = running.daemon.uplink
            assert isinstance(uplink_, DefaultUplink) and uplink_.fleet_thread is not None
            started = uplink_.fleet_thread.call(lambda f: f.start(["uav1", "uav2"]), timeout_s=30.0)
            assert all(r.ok for r in started.values()), started

            def landed() -> bool:
                return all(
                    any(d["armed"] for _, d in states.of(u)) and not states.of(u)[-1][1]["armed"]
                    for u in ("uav1", "uav2")
                )

            wait_until(landed, timeout_s=30.0)

            def tracks() -> dict[str, dict[str, Any]]:
                return {t["track_id"]: t for t in c.status()["tracks"]}

            held = wait_until(lambda: (t := tracks()) and {"flown-uav1-1", "flown-uav2-1"} <= set(t) and t)
            for uav_id in ("uav1", "uav2"):
                got = states.of(uav_id)
                times = [t for t, _ in got]
                assert min(b - a for a, b in zip(times, times[1:], strict=False)) > 0.4  # <= 2 Hz
                docs = [d for _, d in got]
                assert len({(d["lat_deg"], d["lon_deg"]) for d in docs}) > 3  # it moved, and we saw it move
                mission = c.mission(uav_id, plan_id)
                progress = [d["mission_current"] for d in docs if d["armed"]]
                assert progress == sorted(progress) and progress[-1] > progress[0]  # the mission advanced
                assert {d["mission_total"] for d in docs if d["armed"]} == {len(mission["mission"])}
                assert docs[-1]["link"] == "up" and any(d["in_air"] for d in docs)
                fractions = [d["battery_fraction"] for d in docs if d["battery_fraction"] is not None]
                assert fractions[-1] < fractions[0] <= 1.0  # the flight drained the battery
                track = held[f"flown-{uav_id}-1"]
                assert track["kind"] == "uav" and track["vertices"] >= 5
                assert track["detection"] == {"camera_fov_deg": app.scenario.uav_team.camera_fov_deg}
                stored = json.loads(running.daemon.store.payload("alpha", "tracks", f"flown-{uav_id}-1") or b"{}")
                home = (-80.5779, 37.1963)
                path = _mission_path(mission, home, FLAVOURS[uav_id])
                far = max(_distance_to_path_m((x[0], x[1]), path) for x in stored["geometry"]["coordinates"])
                assert far < 5.0, far  # every point lies on the mission's path
            assert "flown-uav3-1" not in held  # uav3 never armed: no sortie
            assert c.status()["terrain"]["revision"] == prepared  # the tracks neither re-prepared nor replanned
            assert len(c.status()["plans"]) == 1
            latest = running.daemon.vehicle_states("alpha")
            assert set(latest) == {"uav1", "uav2", "uav3"} and latest["uav1"]["battery_fraction"] < 1.0
            mocks.stop()
            wait_until(lambda: states.of("uav3")[-1][1]["link"] == "down", timeout_s=5.0)
            sub.undeclare()
    finally:
        mocks.stop()


def test_a_configured_vehicle_is_followed_in_every_incident_and_a_registered_one_only_in_its_own(
    tmp_path: Path, open_client: Callable[..., Client]
) -> None:
    port = free_udp_port()
    url = f"udpin://127.0.0.1:{port}"
    fleet = [{"uav_id": "uav9", "connection_url": url, "system_id": 9, "autopilot": "px4"}]
    uplink = {**FAST_UPLINK, "heartbeat_timeout_s": 1.5}
    app = daemon_app(
        tmp_path, ("alpha", "bravo"), listen=endpoint(), more={"fleet": fleet, "uplink": uplink}, telemetry=TELEMETRY
    )
    specs = [
        (VehicleSpec(sysid, flavour, name=f"uav{sysid}", heartbeat_interval_s=0.25), UdpLinkSpec(gcs_port=port))
        for sysid, flavour in ((9, "px4"), (8, "ardupilot"))
    ]
    mocks = MockRunner(specs).start()
    try:
        with RunningDaemon(Daemon(app)) as running:
            c = open_client(app, "bravo")
            got: dict[str, list[dict[str, Any]]] = defaultdict(list)
            lock = threading.Lock()

            def record(sample: zenoh.Sample) -> None:
                with lock:
                    got[str(sample.key_expr)].append(json.loads(sample.payload.to_bytes()))

            sub = c.session.declare_subscriber("sar/*/vehicle/*/state", record)
            registration = {"connection_url": url, "system_id": 8, "autopilot": "ardupilot"}
            assert c.put("fleet", "uav8", json.dumps(registration).encode())["ok"]
            keys = ("sar/alpha/vehicle/uav9/state", "sar/bravo/vehicle/uav9/state", "sar/bravo/vehicle/uav8/state")
            wait_until(lambda: all(got[k] for k in keys))
            with lock:
                first = {k: got[k][-1] for k in keys}
            assert {d["link"] for d in first.values()} == {"up"} and first[keys[2]]["flight_mode"] is not None
            assert (first[keys[0]]["lat_deg"], first[keys[0]]["armed"]) == (first[keys[1]]["lat_deg"], False)
            assert set(running.daemon.vehicle_states("alpha")) == {"uav9"}  # uav8 is registered in bravo only
            assert set(running.daemon.vehicle_states("bravo")) == {"uav8", "uav9"}
            mocks.stop()
            wait_until(lambda: all(got[k][-1]["link"] == "down" for k in keys), timeout_s=6.0)
            assert not got["sar/alpha/vehicle/uav8/state"]
            sub.undeclare()
    finally:
        mocks.stop()
