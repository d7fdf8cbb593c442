"""Flown tracks: sorties per armed period, thinned points, batched storage that replays as a track put would."""

from __future__ import annotations

import asyncio
import math
from dataclasses import replace
from pathlib import Path

from gcs.config.load import load_config
from gcs.service.flown import FlownTracks, distance_m, next_sortie
from gcs.service.intake import intake_rules
from gcs.service.registry import load_incidents
from gcs.service.store import Store
from gcs.service.tracks import TrackInput, track_payload
from gcs.uplink.telemetry import VehicleTelemetry

APP = load_config()
CFG = replace(APP.service.telemetry, track_interval_s=1.0, track_min_move_m=2.0)
LAT0, LON0 = 37.1963, -80.5779
S_US = 1_000_000


def _at(north_m: float, alt_m: float = 640.0, armed: bool = True) -> VehicleTelemetry:
    lat = LAT0 + math.degrees(north_m / 6_371_000.0)
    return VehicleTelemetry(lat_deg=lat, lon_deg=LON0, alt_amsl_m=alt_m, alt_rel_m=alt_m - 600.0, armed=armed)


def _flown(tmp_path: Path) -> tuple[FlownTracks, Store]:
    store = Store.open(str(tmp_path))
    incidents = load_incidents(store, ("alpha",), intake_rules(APP))
    return FlownTracks(store, incidents, CFG, APP.service.limits, 60.0), store


def test_a_sortie_is_one_track_of_thinned_points_stored_in_batches_and_replayed(tmp_path: Path) -> None:
    flown, store = _flown(tmp_path)

    async def fly() -> list[int]:
        stored_counts = []
        for k in range(20):  # 2 looks a second, 1.5 m north each: a point every 2 looks (>= 1 s and >= 2 m)
            await flown.observe("alpha", "uav1", _at(1.5 * k), S_US * 100 + k * S_US // 2)
            if k == 9:
                await flown.flush()
                stored_counts.append(len(flown.incidents.states["alpha"].tracks["flown-uav1-1"].vertices))
        await flown.observe("alpha", "uav1", _at(30.0, armed=False), S_US * 111)  # disarmed: the sortie ends
        stored_counts.append(len(flown.incidents.states["alpha"].tracks["flown-uav1-1"].vertices))
        return stored_counts

    counts = asyncio.run(fly())
    track = flown.incidents.states["alpha"].tracks["flown-uav1-1"]
    assert counts == [5, 10] and flown.open == {}  # a batch at the flush, the rest when it disarmed
    assert (track.kind, dict(track.detection)) == ("uav", {"camera_fov_deg": 60.0})
    gaps = [distance_m(a, b) for a, b in zip(track.vertices, track.vertices[1:], strict=False)]
    assert all(g >= 2.0 for g in gaps) and [v[0] for v in track.vertices] == sorted(v[0] for v in track.vertices)
    replayed = load_incidents(store, ("alpha",), intake_rules(APP)).states["alpha"].tracks["flown-uav1-1"]
    assert replayed == track  # stored as a track put would be: the restart replays exactly it
    store.close()


def test_the_next_sortie_gets_the_next_number_and_a_parked_vehicle_records_nothing(tmp_path: Path) -> None:
    flown, store = _flown(tmp_path)
    held = TrackInput("flown-uav1-3", "uav", ((S_US, LON0, LAT0, 600.0),), {"camera_fov_deg": 60.0})
    store.put_input("alpha", "tracks", held.track_id, track_payload(held))
    flown.incidents = load_incidents(store, ("alpha",), intake_rules(APP))

    async def sorties() -> None:
        for k in range(6):  # armed but not moving: the first point only
            await flown.observe("alpha", "uav1", _at(0.0), S_US * 10 + k * S_US)
        await flown.observe("alpha", "uav1", _at(0.0, armed=False), S_US * 20)
        await flown.observe("alpha", "uav2", _at(0.0, armed=False), S_US * 20)  # never armed: no sortie

    asyncio.run(sorties())
    tracks = flown.incidents.states["alpha"].tracks
    assert sorted(tracks) == ["flown-uav1-3", "flown-uav1-4"] and len(tracks["flown-uav1-4"].vertices) == 1
    assert next_sortie("uav1", tracks) == 5 and next_sortie("uav10", tracks) == 1
    store.close()


def test_stored_points_and_a_sortie_end_are_told_to_the_daemon_as_observations(tmp_path: Path) -> None:
    store = Store.open(str(tmp_path))
    incidents = load_incidents(store, ("alpha",), intake_rules(APP))
    told: list[tuple[str, str]] = []
    flown = FlownTracks(store, incidents, CFG, APP.service.limits, 60.0, lambda i, k: told.append((i, k)))

    async def fly() -> None:
        for k in range(6):
            await flown.observe("alpha", "uav1", _at(3.0 * k), S_US * 100 + k * S_US)
        assert told == []  # nothing stored yet: the belief has nothing new
        await flown.flush()
        assert told == [("alpha", "tracks")]
        await flown.observe("alpha", "uav1", _at(30.0), S_US * 107)
        await flown.observe("alpha", "uav1", _at(30.0, armed=False), S_US * 108)  # landed and disarmed

    asyncio.run(fly())
    assert told == [("alpha", "tracks"), ("alpha", "tracks"), ("alpha", "sortie_end")]
    store.close()
