"""Mission conversion and fleet upload behind one small interface (:class:`Uplink`).

The default implementation converts with the project's mission conversion (``gcs.mission.plan``: one
:class:`~gcs.mission.items.VehicleMission` per vehicle, for its flavour, over the terrain the plan was made on)
and uploads with the MAVSDK fleet uplink (``gcs.uplink.fleet.Fleet``), imported on first use: while it is
not installed the daemon answers ``upload`` with ``unavailable``. The upload runs on its own event loop in a
worker thread, so MAVSDK traffic never delays the daemon's own loop.
"""

from __future__ import annotations

import asyncio
import importlib
import logging
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict
from typing import Any, Protocol

from gcs.config.fleet import VehicleConfig
from gcs.config.load import AppConfig
from gcs.errors import GcsError, MissionError
from gcs.geo.frames import frame_at
from gcs.geo.geodetic import use_geoid_grid_dir, vertical_shift
from gcs.mission.items import RawItem, VehicleMission
from gcs.mission.plan import convert_plan
from gcs.mission.site import MissionSite, no_fly_zones
from gcs.outputs.plan_geojson import read_plan
from gcs.service.protocol import Code, ServiceError
from planner.scenario import GeoOrigin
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
    """``gcs.mission.plan`` conversion with the ``[mission]`` parameters, and ``gcs.uplink.fleet.Fleet`` with the
    ``[uplink]`` options (see the module docstring)."""

    def __init__(self, app: AppConfig) -> None:
        self.app = app

    def convert(
        self, document: dict[str, Any], terrain: Terrain | None, vehicles: Mapping[str, VehicleConfig]
    ) -> dict[str, VehicleMission]:
        if terrain is None:
            raise ServiceError(Code.CONVERSION_FAILED, "the plan was stored without the terrain it was planned on")
        params = self.app.mission
        try:
            doc = read_plan(document)
            props = doc.properties
            frame = frame_at(GeoOrigin(float(props["origin_lat_deg"]), float(props["origin_lon_deg"])))
            use_geoid_grid_dir(params.geoid_grid_dir)
            shift = vertical_shift(str(props["vertical_datum"]), params.vehicle_vertical_datum)
            site = MissionSite(frame, terrain, shift, no_fly_zones(doc, frame))
            autopilots = {u: v.autopilot for u, v in vehicles.items()}
            speeds = {u: v.speed_m_s for u, v in vehicles.items()}
            converted = convert_plan(doc, site, params, autopilots, speeds, only=list(vehicles))
        except MissionError as err:
            raise ServiceError(Code.CONVERSION_FAILED, str(err), "uav_ids", uav_id=err.uav_id) from None
        except (GcsError, KeyError, ValueError) as err:
            raise ServiceError(Code.CONVERSION_FAILED, f"{type(err).__name__}: {err}") from None
        return {m.uav_id: m.vehicle_mission for m in converted}

    async def upload(
        self,
        vehicles: Sequence[VehicleConfig],
        missions: Mapping[str, VehicleMission],
        progress: UploadProgress | None,
    ) -> dict[str, dict[str, Any]]:
        fleet_module = _require("gcs.uplink.fleet", "the MAVSDK fleet upload (gcs.uplink.fleet)")
        options = getattr(self.app, "uplink", None)
        async with fleet_module.Fleet(list(vehicles), options) as fleet:
            results = await fleet.upload(dict(missions), progress)
        return {uav_id: result_json(r) for uav_id, r in results.items()}


def result_json(result: Any) -> dict[str, Any]:
    """A per-vehicle result (``gcs.uplink.results.VehicleResult`` or a mapping) as a JSON-able dict with ``ok``,
    ``message`` and ``connected`` (whether the vehicle was reached at all)."""
    raw = dict(result) if isinstance(result, Mapping) else asdict(result)
    out: dict[str, Any] = {}
    for key, value in raw.items():
        if isinstance(value, Mapping):
            out[key] = dict(value)
        elif isinstance(value, str | int | float | bool | list) or value is None:
            out[key] = value
    out["ok"] = bool(out.get("ok", out.get("success", False)))
    out.setdefault("message", str(result) if not isinstance(result, Mapping) else "")
    out.setdefault("connected", out["ok"] or out.get("stage") not in (None, "discover"))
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
