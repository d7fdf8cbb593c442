"""Stored plans -> missions -> the fleet: conversion and uploads for the daemon's ``mission`` and ``upload``.

Conversion and the MAVSDK upload run in worker threads (the upload on its own event loop, see
:mod:`gcs.service.uplink`); one upload runs at a time, since a vehicle may serve several incidents. Results are
stored before they are replied, and per-vehicle progress is published on ``sar/<incident>/upload/progress``.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable
from typing import Any

from gcs.config.fleet import VehicleConfig
from gcs.mission.items import VehicleMission
from gcs.service import protocol as p
from gcs.service.protocol import Code, ServiceError
from gcs.service.registry import Incidents
from gcs.service.store import Store, StoredUpload, utc_now
from gcs.service.uplink import Uplink, run_upload_in_thread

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
        plan_id, missions, configs = await self.missions(incident, plan_id, uav_ids)
        key = p.upload_progress_key(incident)

        def progress(uav_id: str, stage: str, fraction: float) -> None:  # upload thread
            body = {
                "incident": incident,
                "plan_id": plan_id,
                "state": "running",
                "uav_id": uav_id,
                "stage": stage,
                "fraction": fraction,
            }
            self.from_thread(self.publish, key, p.dumps(body), p.ENC_JSON, False)

        async with self._lock:
            results = await asyncio.to_thread(
                run_upload_in_thread, self.uplink, list(configs.values()), missions, progress, self.upload_timeout_s
            )
        now = utc_now()
        records = [StoredUpload(incident, plan_id, u, now, bool(r.get("ok")), r) for u, r in sorted(results.items())]
        await asyncio.to_thread(self.store.put_uploads, records)
        self.incidents.uploads[incident].update({r.uav_id: r for r in records})
        state = "done" if all(r.get("ok") for r in results.values()) else "failed"
        self.publish(
            key,
            p.dumps({"incident": incident, "plan_id": plan_id, "state": state, "results": results}),
            p.ENC_JSON,
            True,
        )
        return plan_id, results
