"""Mission conversion and the daemon's long-lived fleet uplink behind one small interface (:class:`Uplink`).

Conversion: ``gcs.mission.plan.convert_plan`` over the site ``gcs.mission.site.build_site`` makes of the stored
plan and the terrain stored with it (one :class:`~gcs.mission.items.VehicleMission` per vehicle, for its flavour).

Upload: one ``gcs.uplink.thread.FleetThread`` for the daemon's lifetime, opened at startup with every vehicle
the daemon knows (its ``[[fleet]]`` and the registered ones) and closed in its shutdown. It holds the one MAVSDK
instance on an event loop of its own, in a thread of its own, so MAVSDK traffic never delays the daemon's loop;
the daemon submits operations to it and awaits them. Vehicles registered later are added as they come
(:meth:`DefaultUplink.track`); each is discovered once and kept, with a watch on its heartbeats
(:meth:`DefaultUplink.links`, shown by ``status``), so an upload to vehicles already known spends no time
connecting or discovering. With ``[service.telemetry] follow`` the fleet also follows each vehicle's telemetry
(:meth:`DefaultUplink.telemetry`, read by ``gcs.service.follow``).
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import logging
from collections.abc import Callable, Coroutine, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any, Protocol

from gcs.config.fleet import VehicleConfig
from gcs.config.load import AppConfig
from gcs.errors import ConfigError, GcsError, MissionError
from gcs.geo.geodetic import LocalFrame
from gcs.mission.items import RawItem, VehicleMission
from gcs.mission.plan import convert_plan
from gcs.mission.site import build_site
from gcs.mission.sortie import plan_sortie_limits
from gcs.outputs.plan_geojson import read_plan
from gcs.service.protocol import Code, ServiceError
from gcs.uplink.fleet import Fleet
from gcs.uplink.links import LinkState
from gcs.uplink.results import VehicleResult, result_json
from gcs.uplink.telemetry import VehicleTelemetry
from gcs.uplink.thread import FleetThread
from gcs.uplink.timing import UploadTiming
from planner.terrain import Terrain

logger = logging.getLogger(__name__)

UploadProgress = Callable[[str, str, float], None]  # (uav_id, stage, fraction)
OPEN_TIMEOUT_S = 10.0  # opening the fleet's connections at startup


@dataclass(frozen=True, slots=True)
class UploadOutcome:
    """results: per ``uav_id``, the JSON object of its ``VehicleResult`` (``result_json``); timing: the stages."""

    results: dict[str, dict[str, Any]]
    timing: UploadTiming


class Uplink(Protocol):
    def convert(
        self, document: dict[str, Any], terrain: Terrain | None, vehicles: Mapping[str, VehicleConfig]
    ) -> dict[str, VehicleMission]:
        """One mission per vehicle in ``vehicles`` (all of which the plan has a path for)."""
        ...

    async def open(self, vehicles: Sequence[VehicleConfig]) -> None:
        """Open the fleet with these vehicles (daemon startup)."""
        ...

    def track(self, vehicles: Sequence[VehicleConfig]) -> None:
        """Connect and look for these vehicles too, from now on (without waiting: a registration came in)."""
        ...

    async def upload(
        self,
        vehicles: Sequence[VehicleConfig],
        missions: Mapping[str, VehicleMission],
        progress: UploadProgress | None,
        timeout_s: float,
    ) -> UploadOutcome:
        """Upload and verify within ``timeout_s``; per ``uav_id`` a JSON result with ``ok`` and ``message``."""
        ...

    def links(self) -> Mapping[int, LinkState]:
        """Every vehicle heard, by system id, from its heartbeats (fast: from memory)."""
        ...

    def telemetry(self) -> Mapping[str, VehicleTelemetry]:
        """The latest telemetry of every vehicle followed, by uav_id (fast: from memory; empty when not following)."""
        ...

    async def close(self, timeout_s: float) -> None:
        """Close the fleet within about ``timeout_s`` (daemon shutdown)."""
        ...


class DefaultUplink:
    """``build_site`` + ``convert_plan`` with the ``[mission]`` parameters, and one long-lived ``FleetThread`` with
    the ``[uplink]`` options (see the module docstring)."""

    def __init__(self, app: AppConfig) -> None:
        self.app = app
        self.fleet_thread: FleetThread | None = None
        self._tracked: dict[str, VehicleConfig] = {}  # what was handed to the fleet (daemon loop only)

    def convert(
        self, document: dict[str, Any], terrain: Terrain | None, vehicles: Mapping[str, VehicleConfig]
    ) -> dict[str, VehicleMission]:
        if terrain is None:
            raise ServiceError(Code.CONVERSION_FAILED, "the plan was stored without the terrain it was planned on")
        params = self.app.mission

        def stored(_frame: LocalFrame, _datum: str) -> Terrain:
            return terrain  # already in the plan's frame and datum

        try:
            doc = read_plan(document)
            site = build_site(doc, params, stored)
            autopilots = {u: v.autopilot for u, v in vehicles.items()}
            speeds = {u: v.speed_m_s for u, v in vehicles.items()}
            defaults = self.app.scenario.uav_defaults
            sorties = {u: plan_sortie_limits(doc, u, v.endurance_s, defaults) for u, v in vehicles.items()}
            converted = convert_plan(doc, site, params, autopilots, speeds, only=list(vehicles), sorties=sorties)
        except MissionError as err:
            raise ServiceError(Code.CONVERSION_FAILED, str(err), "uav_ids", uav_id=err.uav_id) from None
        except (GcsError, KeyError, ValueError) as err:
            raise ServiceError(Code.CONVERSION_FAILED, f"{type(err).__name__}: {err}") from None
        return {m.uav_id: m.vehicle_mission for m in converted}

    async def open(self, vehicles: Sequence[VehicleConfig]) -> None:
        fleet_thread = FleetThread([], self.app.uplink, name="uplink")
        self.fleet_thread = await asyncio.to_thread(fleet_thread.start, False)
        self._tracked = {v.uav_id: v for v in vehicles}
        telemetry = self.app.service.telemetry
        if telemetry.follow:  # every vehicle discovered from now on is followed (gcs.uplink.telemetry)
            await fleet_thread.run(_follow(telemetry.position_rate_hz), OPEN_TIMEOUT_S)
        try:
            await fleet_thread.run(lambda f: f.add(vehicles), OPEN_TIMEOUT_S)  # failures are logged, retried
        except TimeoutError:
            logger.warning("opening the fleet's connections took over %g s; it goes on meanwhile", OPEN_TIMEOUT_S)

    def track(self, vehicles: Sequence[VehicleConfig]) -> None:
        new = [v for v in vehicles if self._tracked.get(v.uav_id) != v]
        if not new or self.fleet_thread is None:
            return
        self._tracked.update({v.uav_id: v for v in new})
        self.fleet_thread.submit(lambda f: f.add(new)).add_done_callback(_log_failure)

    async def upload(
        self,
        vehicles: Sequence[VehicleConfig],
        missions: Mapping[str, VehicleMission],
        progress: UploadProgress | None,
        timeout_s: float,
    ) -> UploadOutcome:
        fleet_thread = self.fleet_thread
        if fleet_thread is None:
            raise ServiceError(Code.UNAVAILABLE, "the fleet uplink is not open")
        self._tracked.update({v.uav_id: v for v in vehicles})

        async def op(fleet: Fleet) -> tuple[dict[str, VehicleResult], UploadTiming]:
            return await fleet.upload_timed(missions, progress, vehicles)

        try:
            results, timing = await fleet_thread.run(op, timeout_s)
        except TimeoutError:
            raise ServiceError(Code.UPLOAD_FAILED, f"the fleet upload did not finish within {timeout_s:g} s") from None
        except ConfigError as err:
            raise ServiceError(Code.UPLOAD_FAILED, str(err)) from None
        return UploadOutcome({uav_id: result_json(r) for uav_id, r in results.items()}, timing)

    def links(self) -> Mapping[int, LinkState]:
        return self.fleet_thread.fleet.links() if self.fleet_thread is not None else {}

    def telemetry(self) -> Mapping[str, VehicleTelemetry]:
        return self.fleet_thread.fleet.telemetry() if self.fleet_thread is not None else {}

    async def close(self, timeout_s: float) -> None:
        fleet_thread, self.fleet_thread = self.fleet_thread, None
        if fleet_thread is not None:
            await asyncio.to_thread(fleet_thread.close, timeout_s)


def _follow(position_rate_hz: float) -> Callable[[Fleet], Coroutine[Any, Any, None]]:
    async def op(fleet: Fleet) -> None:
        fleet.follow(position_rate_hz)

    return op


def _log_failure(future: concurrent.futures.Future[Any]) -> None:
    if not future.cancelled() and future.exception() is not None:
        logger.error("adding vehicles to the fleet failed: %r", future.exception())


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
