"""The fleet uplink: one MAVSDK instance for every vehicle, operations run on all vehicles at once.

    async with Fleet(load_config(path).fleet, UploadOptions()) as fleet:
        results = await fleet.upload({"uav1": mission1, "uav2": mission2}, progress)
        print(format_results(results))

Vehicles are told apart by MAVLink system id and named by ``uav_id``. A vehicle that fails (not
discovered, NACK, timeout, ...) gets a failed ``VehicleResult`` and never holds up the others.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Awaitable, Callable, Iterable, Mapping, Sequence
from types import TracebackType

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk, MavsdkConnectionError

from gcs.config.fleet import VehicleConfig
from gcs.config.uplink import UploadOptions
from gcs.errors import ConfigError
from gcs.mavsdk_log import route_mavsdk_logs
from gcs.mission.items import MissionType, VehicleMission
from gcs.uplink.client import MissionClient
from gcs.uplink.commands import clear_vehicle, download_plan, start_vehicle
from gcs.uplink.discovery import scan_autopilots, wait_for_systems
from gcs.uplink.errors import MissionDownloadError, VehicleConnectError
from gcs.uplink.reasons import REASONS
from gcs.uplink.results import Stage, VehicleResult
from gcs.uplink.transfer import Progress, VehicleUpload

logger = logging.getLogger(__name__)


class Fleet:
    """Async context manager owning the MAVSDK instance; see the module docstring."""

    def __init__(self, vehicles: Sequence[VehicleConfig], options: UploadOptions | None = None) -> None:
        _check_fleet(vehicles)
        self.vehicles = {v.uav_id: v for v in vehicles}
        self.options = options if options is not None else UploadOptions()
        self._sdk: Mavsdk | None = None
        self._clients: dict[str, MissionClient] = {}
        self._autopilots: dict[str, str] = {}
        self._busy: dict[str, asyncio.Lock] = {}  # one operation per vehicle at a time

    async def __aenter__(self) -> Fleet:
        route_mavsdk_logs()
        self._sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        try:
            for url in dict.fromkeys(v.connection_url for v in self.vehicles.values()):
                await self._connect(url)
            missing = await self.discover(self.options.discovery_timeout_s)
        except BaseException:
            self._close()
            raise
        if missing:
            logger.warning("vehicles not available: %s", ", ".join(sorted(missing)))
        return self

    async def __aexit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self._close()

    async def _connect(self, url: str) -> None:
        try:
            await self._mavsdk().add_any_connection(url)
        except MavsdkConnectionError as err:
            users = ", ".join(uid for uid, v in self.vehicles.items() if v.connection_url == url)
            raise VehicleConnectError(users, "connect", "CONNECTION_FAILED", f"{url}: {err}") from err

    def _close(self) -> None:
        self._clients.clear()
        if self._sdk is not None:
            self._sdk.destroy()
            self._sdk = None

    def _mavsdk(self) -> Mavsdk:
        if self._sdk is None:
            raise RuntimeError("Fleet is not open: use 'async with Fleet(...) as fleet'")
        return self._sdk

    @property
    def discovered(self) -> frozenset[str]:
        """uav_ids whose autopilot has been heard (and matches the configured autopilot)."""
        return frozenset(self._clients)

    async def discover(self, timeout_s: float) -> frozenset[str]:
        """Wait up to ``timeout_s`` for the vehicles not yet found; the uav_ids still missing."""
        missing = {v.system_id: uid for uid, v in self.vehicles.items() if uid not in self._clients}
        found = await wait_for_systems(self._mavsdk(), missing, timeout_s) if missing else {}
        for system_id, seen in found.items():
            uav_id = missing[system_id]
            self._autopilots[uav_id] = seen.autopilot
            if seen.autopilot == self.vehicles[uav_id].autopilot:
                self._clients[uav_id] = MissionClient(seen.system, system_id, seen.autopilot, self.options)
        return frozenset(self.vehicles) - self._clients.keys()

    # --- operations on many vehicles ------------------------------------------------------------
    async def upload(
        self, missions: Mapping[str, VehicleMission], progress: Progress | None = None
    ) -> dict[str, VehicleResult]:
        """Upload (and verify) every vehicle's mission, fence and rally, all vehicles concurrently."""
        jobs: dict[str, VehicleUpload] = {}

        async def one(uav_id: str) -> VehicleResult:
            client = await self._client(uav_id)
            if isinstance(client, VehicleResult):
                return client
            mission = missions[uav_id]
            if mission.uav_id != uav_id:
                return _failed(
                    uav_id, Stage.UPLOAD_MISSION, "WRONG_VEHICLE", f"the mission is addressed to {mission.uav_id!r}"
                )
            job = jobs[uav_id] = VehicleUpload(uav_id, self.vehicles[uav_id].autopilot, client, self.options, progress)
            return await job.run(mission)

        def timed_out(uav_id: str) -> VehicleResult | None:
            job = jobs.get(uav_id)
            return job.timed_out(self.options.vehicle_timeout_s) if job is not None else None

        return await self._for_each(missions.keys(), one, Stage.UPLOAD_MISSION, timed_out)

    async def clear(
        self, uav_ids: Iterable[str] | None = None, fence: bool = False, rally: bool = False
    ) -> dict[str, VehicleResult]:
        """Clear the mission (and, if asked, the geofence and rally points) on each vehicle and check
        by download that they are gone (ArduPilot keeps home as mission item 0)."""
        kinds = (
            MissionType.MISSION,
            *((MissionType.FENCE,) if fence else ()),
            *((MissionType.RALLY,) if rally else ()),
        )

        async def one(uav_id: str) -> VehicleResult:
            client = await self._client(uav_id)
            if isinstance(client, VehicleResult):
                return client
            return await clear_vehicle(uav_id, self.vehicles[uav_id].autopilot, client, self.options, kinds)

        return await self._for_each(self._ids(uav_ids), one, Stage.CLEAR)

    async def start(self, uav_ids: Iterable[str] | None = None) -> dict[str, VehicleResult]:
        """Switch each vehicle to its mission flight mode, so it flies the mission it holds."""

        async def one(uav_id: str) -> VehicleResult:
            client = await self._client(uav_id)
            if isinstance(client, VehicleResult):
                return client
            return await start_vehicle(uav_id, client, self.options)

        return await self._for_each(self._ids(uav_ids), one, Stage.START)

    async def download(self, uav_id: str) -> VehicleMission:
        """The mission, fence and rally the vehicle holds now (ArduPilot: home is mission item 0).

        Raises ``VehicleConnectError`` (not available) or ``MissionDownloadError`` (a transfer failed,
        or vehicle_timeout_s passed).
        """
        async with self._busy.setdefault(uav_id, asyncio.Lock()):
            try:
                return await asyncio.wait_for(self._download(uav_id), self.options.vehicle_timeout_s)
            except TimeoutError:
                limit = f"gave up after {self.options.vehicle_timeout_s:.0f} s"
                raise MissionDownloadError(uav_id, "download", "GCS_TIMEOUT", limit) from None

    async def _download(self, uav_id: str) -> VehicleMission:
        client = await self._client(uav_id)
        if isinstance(client, VehicleResult):
            raise VehicleConnectError(uav_id, str(client.stage), client.reason, client.detail)
        plans = {}
        for kind in (MissionType.MISSION, MissionType.FENCE, MissionType.RALLY):
            transfer, _ = await download_plan(client, kind, self.options)
            if not transfer.ok:
                stage = f"download {kind.name.lower()}"
                raise MissionDownloadError(uav_id, stage, transfer.result, REASONS.get(transfer.result, ""))
            plans[kind] = transfer.items
        return VehicleMission(uav_id, plans[MissionType.MISSION], plans[MissionType.FENCE], plans[MissionType.RALLY])

    # --- helpers ----------------------------------------------------------------------------------
    def _ids(self, uav_ids: Iterable[str] | None) -> list[str]:
        return list(self.vehicles) if uav_ids is None else list(uav_ids)

    async def _client(self, uav_id: str) -> MissionClient | VehicleResult:
        """The vehicle's client, or the failed result saying why there is none."""
        vehicle = self.vehicles.get(uav_id)
        if vehicle is None:
            return _failed(uav_id, Stage.DISCOVER, "NOT_IN_FLEET", f"known vehicles: {sorted(self.vehicles)}")
        if uav_id not in self._clients:
            await self.discover(0.0)  # one more look: it may have come up since
        if uav_id in self._clients:
            return self._clients[uav_id]
        heard = self._autopilots.get(uav_id)
        if heard is not None:
            return _failed(
                uav_id,
                Stage.DISCOVER,
                "AUTOPILOT_MISMATCH",
                f"configured as {vehicle.autopilot}, but system id {vehicle.system_id} reports {heard}",
            )
        others = sorted(await scan_autopilots(self._mavsdk()))
        return _failed(
            uav_id,
            Stage.DISCOVER,
            "NOT_DISCOVERED",
            f"no autopilot heartbeat from system id {vehicle.system_id} on {vehicle.connection_url} "
            f"within {self.options.discovery_timeout_s:.0f} s (heard system ids: {others})",
        )

    async def _for_each(
        self,
        uav_ids: Iterable[str],
        one: Callable[[str], Awaitable[VehicleResult]],
        stage: Stage,
        timed_out: Callable[[str], VehicleResult | None] = lambda _: None,
    ) -> dict[str, VehicleResult]:
        """Run ``one`` for every vehicle at once, each bounded by vehicle_timeout_s; never raises for one."""
        ids = list(dict.fromkeys(uav_ids))
        limit_s = self.options.vehicle_timeout_s

        async def serialised(uav_id: str) -> VehicleResult:
            async with self._busy.setdefault(uav_id, asyncio.Lock()):
                return await one(uav_id)

        async def bounded(uav_id: str) -> VehicleResult:
            try:
                return await asyncio.wait_for(serialised(uav_id), limit_s)
            except TimeoutError:
                late = timed_out(uav_id)
                return late or _failed(uav_id, stage, "GCS_TIMEOUT", f"gave up after {limit_s:.0f} s")

        outcomes = await asyncio.gather(*(bounded(uid) for uid in ids), return_exceptions=True)
        results: dict[str, VehicleResult] = {}
        for uav_id, outcome in zip(ids, outcomes, strict=True):
            if isinstance(outcome, VehicleResult):
                results[uav_id] = outcome
            elif isinstance(outcome, Exception):
                logger.error("%s: %s failed unexpectedly", uav_id, stage, exc_info=outcome)
                results[uav_id] = _failed(uav_id, stage, "INTERNAL_ERROR", f"{type(outcome).__name__}: {outcome}")
            else:
                raise outcome  # CancelledError, KeyboardInterrupt: not ours to swallow
        return results


def _failed(uav_id: str, stage: Stage, reason: str, detail: str) -> VehicleResult:
    return VehicleResult(uav_id, False, stage, reason, detail)


def _check_fleet(vehicles: Sequence[VehicleConfig]) -> None:
    ids = [v.uav_id for v in vehicles]
    if len(set(ids)) != len(ids):
        raise ConfigError("fleet", f"uav_id values must be unique, got {ids}")
    system_ids = [v.system_id for v in vehicles]
    if len(set(system_ids)) != len(system_ids):
        raise ConfigError("fleet", f"one MAVSDK instance tells vehicles apart by system_id; got {system_ids}")


def upload_fleet(
    vehicles: Sequence[VehicleConfig],
    missions: Mapping[str, VehicleMission],
    options: UploadOptions | None = None,
    progress: Progress | None = None,
) -> dict[str, VehicleResult]:
    """``Fleet(...).upload(...)`` run to completion with ``asyncio.run`` (not from inside an event loop)."""

    async def main() -> dict[str, VehicleResult]:
        async with Fleet(vehicles, options) as fleet:
            return await fleet.upload(missions, progress)

    return asyncio.run(main())
