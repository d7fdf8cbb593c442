"""The vehicle state document (a contract) and its publication: changes at most every publish_interval_s,
an unchanged state again only every idle_publish_interval_s, nothing before a heartbeat was counted."""

from __future__ import annotations

import asyncio
import json
import time
from dataclasses import replace
from pathlib import Path

from gcs.config.fleet import VehicleConfig
from gcs.config.load import load_config
from gcs.service.flown import FlownTracks
from gcs.service.follow import Follower, state_document
from gcs.service.intake import intake_rules
from gcs.service.registry import load_incidents
from gcs.service.store import Store
from gcs.uplink.links import LinkState
from gcs.uplink.telemetry import VehicleTelemetry, _mission_progress

APP = load_config()
CFG = replace(APP.service.telemetry, publish_interval_s=0.8, idle_publish_interval_s=1.0)
FLEET = (VehicleConfig("uav1", "udpin://127.0.0.1:14540", 1, "px4", 8.0, 1200.0),)
FIELDS = {
    "incident", "uav_id", "time_utc", "lat_deg", "lon_deg", "alt_amsl_m", "alt_rel_m", "position_age_s",
    "battery_fraction", "mission_current", "mission_total", "flight_mode", "armed", "in_air", "link",
    "heartbeat_age_s", "flown_track_id",
}  # fmt: skip


def test_the_state_document_has_the_documented_fields_and_link_from_the_heartbeats() -> None:
    t = VehicleTelemetry(37.2, -80.6, 640.0, 40.0, 0.1, 0.8, 3, 10, "mission", True, True)
    up = state_document("alpha", "uav1", t, LinkState(1, True, 0.2, "px4"), 1_777_000_000_000_000, "flown-uav1-1")
    down = state_document("alpha", "uav1", VehicleTelemetry(), LinkState(1, False, 9.0, "px4"), 0, None)
    assert set(up) == FIELDS and (up["link"], up["battery_fraction"], up["mission_total"]) == ("up", 0.8, 10)
    assert up["time_utc"].endswith("Z") and (down["link"], down["lat_deg"], down["time_utc"]) == (
        "down",
        None,
        "1970-01-01T00:00:00Z",
    )


def test_mission_current_total_is_unknown_when_the_vehicle_says_uint16_max() -> None:
    assert _mission_progress('{"seq": 4, "total": 12}') == (4, 12)
    assert _mission_progress('{"seq": 0, "total": 65535}') == (0, None)
    assert _mission_progress(None) == (None, None) and _mission_progress("not json") == (None, None)


def test_states_are_published_on_change_at_most_every_interval_and_only_once_heard(tmp_path: Path) -> None:
    store = Store.open(str(tmp_path))
    incidents = load_incidents(store, ("alpha", "bravo"), intake_rules(APP))
    published: list[tuple[str, dict]] = []
    telemetry = {"uav1": VehicleTelemetry(37.2, -80.6, 640.0, 40.0, 0.1, 0.9, 0, 5, "hold", False, False)}
    links = {1: LinkState(1, False, None, "px4")}  # discovered, no heartbeat counted yet
    flown = FlownTracks(store, incidents, CFG, APP.service.limits, 60.0)

    def publish(key: str, payload: bytes, _encoding: str, _block: bool) -> None:
        published.append((key, json.loads(payload)))

    follower = Follower(CFG, incidents, FLEET, lambda: telemetry, lambda: links, publish, flown)

    async def looks() -> list[int]:
        counts = []
        await follower.tick()
        counts.append(len(published))  # nothing before a heartbeat
        links[1] = LinkState(1, True, 0.1, "px4")
        for _ in range(3):  # unchanged, three looks within 0.3 s: once per incident
            await follower.tick()
            await asyncio.sleep(0.1)
        counts.append(len(published))
        telemetry["uav1"] = replace(telemetry["uav1"], lat_deg=37.21)
        await follower.tick()  # changed, but too soon
        counts.append(len(published))
        await asyncio.sleep(0.6)
        await follower.tick()  # changed, and the interval has passed
        counts.append(len(published))
        await asyncio.sleep(1.05)
        await follower.tick()  # unchanged, but idle_publish_interval_s old
        counts.append(len(published))
        return counts

    started = time.monotonic()
    counts = asyncio.run(looks())
    assert time.monotonic() - started < 4.0
    assert counts == [0, 2, 2, 4, 6]
    assert {k for k, _ in published} == {"sar/alpha/vehicle/uav1/state", "sar/bravo/vehicle/uav1/state"}
    assert published[-1][1]["lat_deg"] == 37.21 and follower.states("bravo")["uav1"]["lat_deg"] == 37.21
    store.close()
