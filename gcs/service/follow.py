"""Following the vehicles: ``sar/<incident>/vehicle/<uav_id>/state`` and the flown tracks.

A task on the daemon's loop looks at the fleet every ``[service.telemetry] publish_interval_s`` (>= 0.5 s),
or every ``track_interval_s`` when that is shorter: the telemetry it follows (``Uplink.telemetry``,
``gcs.uplink.telemetry``) and the heartbeats (``Uplink.links``), both read from memory, so nothing here
waits on MAVSDK. Each vehicle belongs to the incidents it is in: those it is registered in, and every
incident the daemon owns for a configured ``[[fleet]]`` vehicle (as ``IncidentState.vehicles`` says). For
each (incident, vehicle) heard (a HEARTBEAT counted since the fleet opened) the state
(:func:`state_document`) is kept (:meth:`Follower.states`), published when it changed (at most once per
``publish_interval_s``: <= 2 Hz) or every ``idle_publish_interval_s`` when it did not, and handed to
:class:`gcs.service.flown.FlownTracks`, which records the sorties; their points are stored every
``track_flush_interval_s``. ``docs/api.md`` ("Vehicle state") documents the JSON.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from collections.abc import Callable, Mapping
from typing import Any

from gcs.config.fleet import VehicleConfig
from gcs.config.service import TelemetryConfig
from gcs.service import protocol as p
from gcs.service.flown import FlownTracks
from gcs.service.registry import Incidents
from gcs.service.tracks import format_utc
from gcs.uplink.links import LinkState
from gcs.uplink.telemetry import VehicleTelemetry

logger = logging.getLogger(__name__)

Publish = Callable[[str, bytes, str, bool], None]
VOLATILE = ("time_utc", "heartbeat_age_s", "position_age_s")  # not a change of state by themselves


def state_document(
    incident: str, uav_id: str, t: VehicleTelemetry, link: LinkState, time_us: int, track_id: str | None
) -> dict[str, Any]:
    """The ``sar.vehicle_state.v1`` JSON of one vehicle (``docs/api.md``, "Vehicle state")."""
    return {
        "incident": incident,
        "uav_id": uav_id,
        "time_utc": format_utc(time_us),
        "lat_deg": t.lat_deg,
        "lon_deg": t.lon_deg,
        "alt_amsl_m": t.alt_amsl_m,
        "alt_rel_m": t.alt_rel_m,
        "position_age_s": None if t.position_age_s is None else round(t.position_age_s, 3),
        "battery_fraction": t.battery_fraction,
        "mission_current": t.mission_current,
        "mission_total": t.mission_total,
        "flight_mode": t.flight_mode,
        "armed": t.armed,
        "in_air": t.in_air,
        "link": "up" if link.connected else "down",
        "heartbeat_age_s": None if link.heartbeat_age_s is None else round(link.heartbeat_age_s, 3),
        "flown_track_id": track_id,
    }


def _steady(doc: Mapping[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in doc.items() if k not in VOLATILE}


class Follower:
    """The following task and the latest state of every (incident, vehicle)."""

    def __init__(
        self,
        cfg: TelemetryConfig,
        incidents: Incidents,
        configured_fleet: tuple[VehicleConfig, ...],
        telemetry: Callable[[], Mapping[str, VehicleTelemetry]],
        links: Callable[[], Mapping[int, LinkState]],
        publish: Publish,
        flown: FlownTracks,
        now_us: Callable[[], int] | None = None,
    ) -> None:
        """``now_us``: the daemon's clock (flown points and ``time_utc``; default the wall clock)."""
        self.now_us = now_us or (lambda: time.time_ns() // 1000)
        self.cfg = cfg
        self.incidents = incidents
        self.configured_fleet = configured_fleet
        self.telemetry = telemetry
        self.links = links
        self.publish = publish
        self.flown = flown
        self._latest: dict[str, dict[str, dict[str, Any]]] = {}  # incident -> uav_id -> state; replaced, not changed
        self._published: dict[tuple[str, str], tuple[dict[str, Any], float]] = {}  # (steady state, monotonic s)
        self._task: asyncio.Task[None] | None = None

    def states(self, incident: str) -> dict[str, dict[str, Any]]:
        """The latest state of each vehicle of ``incident`` followed so far, by uav_id (a copy; any thread)."""
        return {u: dict(doc) for u, doc in self._latest.get(incident, {}).items()}

    def start(self) -> None:
        self._task = asyncio.get_running_loop().create_task(self._run(), name="follow-vehicles")

    async def stop(self) -> None:
        """Stop following and store the flown points still pending."""
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
            self._task = None
        await self.flown.close()

    async def _run(self) -> None:
        next_flush_s = time.monotonic() + self.cfg.track_flush_interval_s
        while True:
            try:
                await self.tick()
                if time.monotonic() >= next_flush_s:
                    next_flush_s = time.monotonic() + self.cfg.track_flush_interval_s
                    await self.flown.flush()
            except Exception:  # never let one bad look stop following
                logger.exception("following the vehicles failed")
            await asyncio.sleep(min(self.cfg.publish_interval_s, self.cfg.track_interval_s))

    async def tick(self) -> None:
        """One look at every followed vehicle of every incident."""
        telemetry, links = self.telemetry(), self.links()
        if not telemetry:
            return
        time_us = self.now_us()
        for incident, state in list(self.incidents.states.items()):
            latest: dict[str, dict[str, Any]] = {}
            for uav_id, fleet_input in state.vehicles(self.configured_fleet).items():
                t, link = telemetry.get(uav_id), links.get(fleet_input.vehicle.system_id)
                if t is None or link is None or link.heartbeat_age_s is None:
                    continue  # not followed, or no heartbeat counted yet (just discovered)
                await self.flown.observe(incident, uav_id, t, time_us)
                doc = state_document(incident, uav_id, t, link, time_us, self.flown.track_of(incident, uav_id))
                latest[uav_id] = doc
                self._offer(incident, uav_id, doc)
            self._latest = {**self._latest, incident: latest}

    def _offer(self, incident: str, uav_id: str, doc: dict[str, Any]) -> None:
        """Publish ``doc`` when it changed, or when the last publication is ``idle_publish_interval_s`` old."""
        now_s = time.monotonic()
        steady = _steady(doc)
        last = self._published.get((incident, uav_id))
        if last is not None:
            since_s = now_s - last[1]
            unchanged = last[0] == steady and since_s < self.cfg.idle_publish_interval_s
            if since_s < self.cfg.publish_interval_s or unchanged:
                return
        self._published[(incident, uav_id)] = (steady, now_s)
        key = p.vehicle_state_key(incident, uav_id)
        self.publish(key, p.dumps(doc), f"{p.ENC_JSON};{p.SCHEMA_VEHICLE_STATE}", False)
