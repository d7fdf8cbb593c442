"""Stored plans -> missions -> the fleet: conversion and uploads for the daemon's ``mission`` and ``upload``.

Conversion runs in a worker thread; uploads run on the daemon's long-lived fleet (its own event loop and thread,
see :mod:`gcs.service.uplink`), which knows every vehicle the daemon does: opened with them at startup, told of
each registration as it comes, closed at shutdown. One upload runs at a time, since a vehicle may serve several
incidents. Results are stored before they are replied, per-vehicle progress is published on
``sar/<incident>/upload/progress``, and each upload's stage timings are logged at INFO.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Callable, Mapping
from typing import Any

from gcs.config.fleet import VehicleConfig
from gcs.mission.items import VehicleMission
from gcs.service import protocol as p
from gcs.service.protocol import Code, ServiceError
from gcs.service.registry import Incidents
from gcs.service.store import Store, StoredUpload, utc_now
from gcs.service.uplink import Uplink
from gcs.uplink.links import LinkState
from gcs.uplink.timing import UploadTiming

logger = logging.getLogger(__name__)

Publish = Callable[[str, bytes, str, bool], None]
FromThread = Callable[..., None]


class FleetOps:
    """Missions and uploads of one daemon's stored plans."""

    def __init__(
        self,
        store: Store,
        incidents: Incidents,
        configured_fleet: tuple[VehicleConfig, ...],
        uplink: Uplink,
        publish: Publish,
        from_thread: FromThread,
        upload_timeout_s: float,
    ) -> None:
        self.store = store
        self.incidents = incidents
        self.configured_fleet = configured_fleet
        self.uplink = uplink
        self.publish = publish
        self.from_thread = from_thread
        self.upload_timeout_s = upload_timeout_s
        self._lock = asyncio.Lock()

    # --- the fleet's lifetime and vehicles -------------------------------------------------------------------
    def known_vehicles(self) -> list[VehicleConfig]:
        """The configured ``[[fleet]]`` and every incident's registered vehicles."""
        return [
            fleet_input.vehicle
            for state in self.incidents.states.values()
            for fleet_input in state.vehicles(self.configured_fleet).values()
        ] or list(self.configured_fleet)

    async def open(self) -> None:
        await self.uplink.open(self.known_vehicles())

    async def close(self, timeout_s: float) -> None:
        await self.uplink.close(timeout_s)

    def track(self, incident: str) -> None:
        """The incident's inputs changed: the fleet learns of any vehicle registered (or changed) there."""
        vehicles = self.incidents.states[incident].vehicles(self.configured_fleet)
        self.uplink.track([v.vehicle for v in vehicles.values()])

    def links(self) -> Mapping[int, LinkState]:
        return self.uplink.links()

    def _targets(
        self, incident: str, plan_id: str, uav_ids: tuple[str, ...] | None
    ) -> tuple[str, dict[str, VehicleConfig]]:
        plan = self.incidents.find_plan(incident, plan_id)
        if plan is None:
            raise ServiceError(Code.UNKNOWN_PLAN, f"incident {incident!r} has no plan {plan_id!r}", "plan_id")
        in_plan = list(plan.summary.get("uav_ids", []))
        vehicles = self.incidents.states[incident].vehicles(self.configured_fleet)
        targets = list(uav_ids) if uav_ids is not None else in_plan
        for uav_id in targets:
            if uav_id not in in_plan:
                raise ServiceError(
                    Code.UNKNOWN_UAV, f"plan {plan.plan_id} has no path for {uav_id!r} (has {in_plan})", "uav_ids"
                )
            if uav_id not in vehicles:
                raise ServiceError(Code.UNKNOWN_UAV, f"vehicle {uav_id!r} is not registered", "uav_ids")
        return plan.plan_id, {u: vehicles[u].vehicle for u in targets}

    async def missions(
        self, incident: str, plan_id: str, uav_ids: tuple[str, ...] | None
    ) -> tuple[str, dict[str, VehicleMission], dict[str, VehicleConfig]]:
        """The stored plan ``plan_id`` (or ``latest``) converted for ``uav_ids`` (default: all its vehicles)."""
        plan_id, configs = self._targets(incident, plan_id, uav_ids)
        document = await asyncio.to_thread(self.store.plan_document, plan_id)
        terrain = await asyncio.to_thread(self.store.plan_terrain, plan_id)
        try:
            missions = await asyncio.to_thread(self.uplink.convert, document or {}, terrain, configs)
        except ServiceError:
            raise
        except Exception as exc:  # a conversion bug must become an error reply, not a crash
            logger.exception("conversion of plan %s failed", plan_id)
            raise ServiceError(Code.CONVERSION_FAILED, f"{type(exc).__name__}: {exc}") from exc
        return plan_id, missions, configs

    async def upload(self, incident: str, plan_id: str, uav_ids: tuple[str, ...] | None) -> tuple[str, dict[str, Any]]:
        """Convert, upload and verify; the results are stored before they are returned."""
        started_s = time.monotonic()
        plan_id, missions, configs = await self.missions(incident, plan_id, uav_ids)
        convert_s = time.monotonic() - started_s
        progress = self._progress(incident, plan_id)
        async with self._lock:
            outcome = await self.uplink.upload(list(configs.values()), missions, progress, self.upload_timeout_s)
        await self._record(incident, plan_id, outcome.results)
        _log_timing(f"{incident}/{plan_id}", convert_s, outcome.timing, time.monotonic() - started_s)
        return plan_id, outcome.results

    async def _record(self, incident: str, plan_id: str, results: dict[str, dict[str, Any]]) -> None:
        """Store the results, show them in ``status`` and publish the final progress message."""
        now = utc_now()
        records = [StoredUpload(incident, plan_id, u, now, bool(r.get("ok")), r) for u, r in sorted(results.items())]
        await asyncio.to_thread(self.store.put_uploads, records)
        self.incidents.uploads[incident].update({r.uav_id: r for r in records})
        state = "done" if all(r.get("ok") for r in results.values()) else "failed"
        body = {"incident": incident, "plan_id": plan_id, "state": state, "results": results}
        self.publish(p.upload_progress_key(incident), p.dumps(body), p.ENC_JSON, True)

    def _progress(self, incident: str, plan_id: str) -> Callable[[str, str, float], None]:
        key = p.upload_progress_key(incident)

        def progress(uav_id: str, stage: str, fraction: float) -> None:  # the fleet's thread
            body = {
                "incident": incident,
                "plan_id": plan_id,
                "state": "running",
                "uav_id": uav_id,
                "stage": stage,
                "fraction": fraction,
            }
            self.from_thread(self.publish, key, p.dumps(body), p.ENC_JSON, False)

        return progress


def _log_timing(what: str, convert_s: float, timing: UploadTiming, total_s: float) -> None:
    """One INFO line per upload request; the ``UploadTiming`` rides along as the record's ``upload_timing``."""
    line = "upload %s: convert %.3f s, %s; request total %.3f s"
    logger.info(line, what, convert_s, timing.describe(), total_s, extra={"upload_timing": timing})
