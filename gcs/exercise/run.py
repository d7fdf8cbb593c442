"""``sar-gcs exercise``: a whole incident, simulated end to end through the real daemon and flying mock vehicles.

The daemon (real Zenoh on loopback, its clock running ``time_scale`` times faster: ``[service] clock_rate``) and
a mock fleet flying at the same ``time_scale`` are started; the scenario's inputs are put as a command post would
(the LKP with ``time_utc`` so that the search starts now). Then, sortie after sortie:

1. the ground teams' GPS tracks so far are put (``sar/<incident>/tracks/<id>``, extended at each put);
2. the belief is read (``sar/<incident>/belief``, a GeoTIFF) and drawn, with the hidden person marked;
3. a ``pos`` plan is asked for ``at_utc`` now (from the updated belief), uploaded, and the vehicles started;
4. the vehicles fly; the daemon follows them and records their flown tracks; when all have landed the
   batteries are swapped (``[exercise] turnaround_s``);
5. the hidden person (:mod:`gcs.exercise.truth`) is found or not by what was flown and walked so far.

It stops when the person is found, after ``max_sorties`` or at the end of the search, and writes
``timeline.json``, ``belief_<k>.png`` before each sortie and ``tracks.geojson`` (flown and walked).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from gcs.config.load import AppConfig, load_config
from gcs.demo import CRAFT, demo_fleet, free_tcp_port, free_udp_port, mock_specs
from gcs.exercise.pictures import draw_belief
from gcs.exercise.truth import Found, Truth
from gcs.geo.geodetic import LocalFrame
from gcs.planning.world import build_scenario
from gcs.service.client import Client, PutItem
from gcs.service.daemon import Daemon
from gcs.service.embedded import RunningDaemon
from gcs.service.scenario_inputs import scenario_inputs, with_lkp_time
from gcs.service.times import format_utc
from planner.plan import TimedTrack
from planner.scenario import Scenario
from sitl_mocks.runner import MockRunner

INCIDENT = "exercise"
Say = Callable[[str], None]


@dataclass(frozen=True)
class ExerciseResult:
    found: Found | None
    sorties: int
    timeline: list[dict[str, Any]]
    files: tuple[Path, ...]


def exercise_config(paths: tuple[Path, ...], out: Path, time_scale: float) -> AppConfig:
    ep = f"tcp/127.0.0.1:{free_tcp_port()}"
    # flown tracks as dense on the incident's clock as in operations: looks and positions time_scale times as often
    telemetry = {"position_rate_hz": min(2.0 * time_scale, 50.0), "track_interval_s": max(1.0 / time_scale, 0.02)}
    overrides: dict[str, Any] = {
        "service": {"daemon_id": "exercise", "incidents": [INCIDENT], "data_dir": str(out / "daemon"),
                    "prepare_debounce_s": 0.05, "clock_rate": time_scale, "telemetry": telemetry},
        "zenoh": {"mode": "router", "listen": [ep], "connect": []},
        "client": {"connect": [ep], "incident": INCIDENT, "timeout_s": 600.0, "ack_timeout_s": 30.0},
        "mock_fleet": {"time_scale": time_scale},
    }  # fmt: skip
    return load_config(*paths, overrides=overrides)


class Exercise:
    """One exercise (see the module docstring); :meth:`run` inside the daemon and the mocks."""

    def __init__(self, app: AppConfig, seed: int, out: Path, say: Say) -> None:
        lp = replace(app.scenario.lost_person, seed=app.scenario.lost_person.seed + seed)
        self.app = replace(app, scenario=replace(app.scenario, lost_person=lp))
        self.out = out
        self.say = say
        self.scenario: Scenario = build_scenario(self.app.scenario)
        self.frame = LocalFrame(self.app.scenario.origin)
        x = self.app.exercise
        self.truth = Truth(self.app, self.scenario, seed, x.searchers[seed % len(x.searchers)])
        self.timeline: list[dict[str, Any]] = []
        self.time_scale = float(self.app.service.clock_rate)

    # --- the incident's clock ----------------------------------------------------------------------------------
    def now_s(self, daemon: Daemon) -> float:
        """Seconds since the search start on the daemon's clock."""
        return (daemon.clock.now_us() - self.start_us) / 1e6

    def utc(self, t_s: float) -> str:
        return format_utc(self.start_us + int(t_s * 1e6))

    def note(self, daemon: Daemon, kind: str, **details: Any) -> None:
        t = self.now_s(daemon)
        self.timeline.append({"t_s": round(t, 1), "utc": self.utc(t), "kind": kind, **details})
        self.say(f"+{t / 60:5.1f} min  {kind}  " + ", ".join(f"{k} {v}" for k, v in details.items()))

    # --- the run -----------------------------------------------------------------------------------------------
    def run(self) -> ExerciseResult:
        udp_port = free_udp_port()
        fleet = demo_fleet(self.app, udp_port)
        with (
            MockRunner(mock_specs(self.app, fleet, self.scenario, udp_port)) as mocks,
            RunningDaemon(Daemon(self.app)) as running,
            Client.open(self.app.client) as client,
        ):
            client.wait_for_daemon(30.0, owner=True)
            daemon = running.daemon
            self.start_us = daemon.clock.now_us()
            items = scenario_inputs(self.app.scenario, fleet, self.scenario.terrain)
            start_s = self.app.scenario.timing.search_start_s  # the search starts now on the daemon's clock
            client.put_many(with_lkp_time(items, self.start_us - int(start_s * 1e6), self.start_us))
            self.note(daemon, "inputs", count=len(items), searchers=self.truth.searchers)
            found = self._sorties(client, daemon, mocks)
            flown = self._flown(daemon)
            walked = self.truth.walked_until(self.now_s(daemon))
        files = self._write(found, flown, walked)
        return ExerciseResult(found, sum(1 for e in self.timeline if e["kind"] == "launched"), self.timeline, files)

    def _sorties(self, client: Client, daemon: Daemon, mocks: MockRunner) -> Found | None:
        x, timing = self.app.exercise, self.app.scenario.timing
        for k in range(x.max_sorties):
            if self.now_s(daemon) >= timing.search_duration_s - 60.0:
                break
            daemon.clock.hold()  # the command post's work between sorties takes no incident time
            try:
                self._put_team_tracks(client, daemon)
                time.sleep(2.0 * self.app.service.prepare_debounce_s + 0.5)  # the belief refreshes on the tracks
                self._draw_belief(client, daemon, k)
                plan_id = self._plan_and_upload(client, daemon, k)
            finally:
                daemon.clock.release()
            self._start(daemon, k)
            self._wait_landed(daemon, k)
            found = self.truth.found(self._flown(daemon), self.now_s(daemon))
            if found is not None:
                self.note(daemon, "found", at_min=round(found.time_s / 60.0, 1), by=found.by)
                return found
            self._swap_batteries(mocks)
            self.note(daemon, "turnaround", plan_id=plan_id, seconds=x.turnaround_s)
            time.sleep(x.turnaround_s / self.time_scale)
        found = self.truth.found(self._flown(daemon), timing.search_duration_s)  # the teams search on to the end
        if found is None:
            self.note(daemon, "not found", by_the_end_of_the_search_min=round(timing.search_duration_s / 60.0, 1))
        else:
            self.note(daemon, "found", at_min=round(found.time_s / 60.0, 1), by=found.by)
        return found

    def _plan_and_upload(self, client: Client, daemon: Daemon, k: int) -> str:
        x = self.app.exercise
        at = self.utc(self.now_s(daemon))
        doc = client.plan(method="pos", at_utc=at, time_limit_s=x.planner_time_budget_s, timeout_s=900.0)
        plan_id = str(doc["properties"]["plan_id"])
        self.note(daemon, "planned", sortie=k + 1, plan_id=plan_id, at_utc=at)
        upload = client.upload(plan_id, timeout_s=300.0)
        bad = {u: r.get("message") for u, r in upload["results"].items() if not r.get("ok")}
        if bad:
            raise RuntimeError(f"exercise: sortie {k + 1} upload failed: {bad}")
        return plan_id

    def _start(self, daemon: Daemon, k: int) -> None:
        fleet_thread = getattr(daemon.uplink, "fleet_thread", None)
        if fleet_thread is None:
            raise RuntimeError("exercise: the daemon's fleet uplink is not open")
        started = fleet_thread.call(lambda f: f.start([u for u, _, _ in CRAFT]), timeout_s=60.0)
        refused = {u: f"{r.stage} {r.reason}: {r.detail}" for u, r in started.items() if not r.ok}
        if refused:
            raise RuntimeError(f"exercise: sortie {k + 1} could not start: {refused}")
        self.note(daemon, "launched", sortie=k + 1, vehicles=len(started))

    def _wait_landed(self, daemon: Daemon, k: int) -> None:
        """Until every vehicle was seen armed and is disarmed again (PX4 and ArduPilot disarm after landing)."""
        flew: set[str] = set()
        deadline = time.monotonic() + 4.0 * self.app.scenario.uav_team.uavs[0].endurance_s / self.time_scale + 60
        while time.monotonic() < deadline:
            states = daemon.vehicle_states(INCIDENT)
            flew |= {u for u, s in states.items() if s.get("armed")}
            if flew >= {u for u, _, _ in CRAFT} and not any(s.get("armed") for s in states.values()):
                self.note(daemon, "landed", sortie=k + 1)
                time.sleep(0.5)  # the flown track is stored at the disarm
                return
            time.sleep(0.1)
        raise RuntimeError(f"exercise: sortie {k + 1}: the vehicles did not all land in time (flew: {sorted(flew)})")

    def _swap_batteries(self, mocks: MockRunner) -> None:
        for _, sysid, _ in CRAFT:
            mocks.inspect(sysid, lambda v: setattr(v.flight, "air_time_s", 0.0))

    # --- what the command post hears ---------------------------------------------------------------------------
    def _put_team_tracks(self, client: Client, daemon: Daemon) -> None:
        items = []
        for track_id, tr in self.truth.walked_until(self.now_s(daemon)):
            lonlat = self.frame.to_wgs84_deg(tr.positions_enu_m)
            feature = {
                "type": "Feature",
                "geometry": {"type": "LineString", "coordinates": [[float(a), float(b)] for a, b in lonlat]},
                "properties": {"kind": "searcher", "times_utc": [self.utc(float(t)) for t in tr.times_s]},
            }
            items.append(PutItem("tracks", f"team-{track_id}", json.dumps(feature).encode()))
        if items:
            client.put_many(items)
            self.note(daemon, "team tracks", tracks=len(items))

    def _flown(self, daemon: Daemon) -> list[TimedTrack]:
        """The UAV tracks the daemon recorded, on the scenario's frame and clock."""
        out = []
        state = daemon.incidents.states[INCIDENT]
        for track in state.tracks.values():
            if track.kind != "uav" or len(track.vertices) < 2:
                continue
            v = np.array([(t, lon, lat, alt if alt is not None else np.nan) for t, lon, lat, alt in track.vertices])
            xy = self.frame.to_enu_m(v[:, 1], v[:, 2])
            agl = v[:, 3] - self.scenario.terrain.elevation_at(xy)
            out.append(TimedTrack((v[:, 0] - self.start_us) / 1e6, xy, np.nan_to_num(agl, nan=0.0)))
        return out

    def _draw_belief(self, client: Client, daemon: Daemon, k: int) -> None:
        at = self.utc(self.now_s(daemon))
        tiff = client.request("belief", body={"at_utc": at}).payload.to_bytes()
        path = self.out / f"belief_{k + 1}.png"
        person = self.frame.to_wgs84_deg(self.truth.position_at(self.now_s(daemon))[None])[0]
        pos = draw_belief(tiff, path, self.frame, self.scenario, self._flown(daemon),
                          [t for _, t in self.truth.walked_until(self.now_s(daemon))], person,
                          f"before sortie {k + 1}, {at}")  # fmt: skip
        self.note(daemon, "belief", sortie=k + 1, picture=path.name, pos_so_far=pos)

    # --- outputs -----------------------------------------------------------------------------------------------
    def _write(
        self, found: Found | None, flown: list[TimedTrack], walked: list[tuple[str, TimedTrack]]
    ) -> tuple[Path, ...]:
        summary = {
            "scenario": self.app.scenario.name,
            "searchers": self.truth.searchers,
            "time_scale": self.time_scale,
            "found": None if found is None else {"time_s": found.time_s, "by": found.by},
            "timeline": self.timeline,
        }
        timeline = self.out / "timeline.json"
        timeline.write_text(json.dumps(summary, indent=2) + "\n")
        tracks = self.out / "tracks.geojson"
        features = [self._line(t, "uav", f"flown-{i + 1}") for i, t in enumerate(flown)]
        features += [self._line(t, "searcher", track_id) for track_id, t in walked]
        tracks.write_text(json.dumps({"type": "FeatureCollection", "features": features}) + "\n")
        return (timeline, tracks, *sorted(self.out.glob("belief_*.png")))

    def _line(self, track: TimedTrack, kind: str, name: str) -> dict[str, Any]:
        lonlat = self.frame.to_wgs84_deg(track.positions_enu_m)
        return {
            "type": "Feature",
            "geometry": {"type": "LineString", "coordinates": [[float(a), float(b)] for a, b in lonlat]},
            "properties": {"kind": kind, "name": name, "times_utc": [self.utc(float(t)) for t in track.times_s]},
        }


def run_exercise(paths: tuple[Path, ...], seed: int, out: Path, time_scale: float, say: Say) -> ExerciseResult:
    """See the module docstring. ``paths``: the scenario file first, then extra TOML."""
    out.mkdir(parents=True, exist_ok=True)
    for old in [*out.glob("belief_*.png"), out / "timeline.json"]:
        old.unlink(missing_ok=True)
    app = exercise_config(paths, out, time_scale)
    return Exercise(app, seed, out, say).run()
