"""Mission conversion and fleet upload behind one small interface (:class:`Uplink`).

The default implementation uses the project's conversion (``gcs.mission``: plan -> one
:class:`~gcs.mission_items.VehicleMission` per vehicle, for its flavour) and the MAVSDK fleet upload
(``gcs.fleet.Fleet``). Both are imported on first use; while they are not installed the daemon answers
``upload`` and ``mission/<uav_id>`` with ``unavailable``. The upload runs on its own event loop in a worker
thread, so MAVSDK traffic never delays the daemon's own loop.
"""

from __future__ import annotations

import asyncio
import importlib
import logging
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict
from typing import Any, Protocol

from gcs.mission_items import RawItem, VehicleMission
from gcs.service.protocol import Code, ServiceError
from gcs.vehicles import VehicleConfig
from planner.terrain import Terrain

logger = logging.getLogger(__name__)

UploadProgress = Callable[[str, str, float], None]  # (uav_id, stage, fraction)


class Uplink(Protocol):
    def convert(
        self, document: dict[str, Any], terrain: Terrain | None, vehicles: Mapping[str, VehicleConfig]
    ) -> dict[str, VehicleMission]:
        """One mission per vehicle in ``vehicles`` (all of which the plan has a path for)."""
        ...

    async def upload(
        self,
        vehicles: Sequence[VehicleConfig],
        missions: Mapping[str, VehicleMission],
        progress: UploadProgress | None,
    ) -> dict[str, dict[str, Any]]:
        """Upload and verify; per ``uav_id`` a JSON-able result with at least ``ok`` (bool) and ``message``."""
        ...


def _require(module: str, what: str) -> Any:
    try:
        return importlib.import_module(module)
    except ImportError as err:
        raise ServiceError(Code.UNAVAILABLE, f"{what} is not available in this installation ({err})") from None


class DefaultUplink:
    """``gcs.mission`` + ``gcs.fleet`` (see the module docstring)."""

    def convert(
        self, document: dict[str, Any], terrain: Terrain | None, vehicles: Mapping[str, VehicleConfig]
    ) -> dict[str, VehicleMission]:
        mission = _require("gcs.mission", "mission conversion (gcs.mission)")
        converted: dict[str, VehicleMission] = mission.plan_to_missions(document, vehicles)
        return converted

    async def upload(
        self,
        vehicles: Sequence[VehicleConfig],
        missions: Mapping[str, VehicleMission],
        progress: UploadProgress | None,
    ) -> dict[str, dict[str, Any]]:
        fleet_module = _require("gcs.fleet", "the MAVSDK fleet upload (gcs.fleet)")
        async with fleet_module.Fleet(list(vehicles), fleet_module.FleetOptions()) as fleet:
            results = await fleet.upload(dict(missions), progress)
        return {uav_id: result_json(r) for uav_id, r in results.items()}


def result_json(result: Any) -> dict[str, Any]:
    """A per-vehicle result object (dataclass or mapping) as JSON-able dict with ``ok`` and ``message``."""
    out = dict(result) if isinstance(result, Mapping) else asdict(result)
    out = {k: v for k, v in out.items() if isinstance(v, str | int | float | bool | list | dict) or v is None}
    out.setdefault("ok", bool(out.get("success", False)))
    out.setdefault("message", "")
    return out


def run_upload_in_thread(
    uplink: Uplink,
    vehicles: Sequence[VehicleConfig],
    missions: Mapping[str, VehicleMission],
    progress: UploadProgress | None,
    timeout_s: float,
) -> dict[str, dict[str, Any]]:
    """Blocking: run ``uplink.upload`` on a fresh event loop (call this from a worker thread)."""

    async def bounded() -> dict[str, dict[str, Any]]:
        return await asyncio.wait_for(uplink.upload(vehicles, missions, progress), timeout_s)

    try:
        return asyncio.run(bounded())
    except TimeoutError:
        raise ServiceError(Code.UPLOAD_FAILED, f"the fleet upload did not finish within {timeout_s:g} s") from None


def mission_json(mission: VehicleMission, autopilot: str, plan_id: str) -> dict[str, Any]:
    """The ``mission/<uav_id>`` reply body."""

    def items(raw: tuple[RawItem, ...]) -> list[dict[str, Any]]:
        return [asdict(i) for i in raw]

    return {
        "plan_id": plan_id,
        "uav_id": mission.uav_id,
        "autopilot": autopilot,
        "mission": items(mission.mission),
        "fence": items(mission.fence),
        "rally": items(mission.rally),
    }
