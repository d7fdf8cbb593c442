"""The fleet uplink: one MAVSDK instance for every vehicle, operations run on all vehicles at once.

    async with Fleet(load_config(path).fleet, load_config(path).uplink) as fleet:
        results = await fleet.upload({"uav1": mission1, "uav2": mission2}, progress)
        print(format_results(results))

Vehicles are told apart by MAVLink system id and named by ``uav_id``. A vehicle that fails (not
discovered, NACK, timeout, ...) gets a failed ``VehicleResult`` and never holds up the others.

A ``Fleet`` may live long (the daemon keeps one open, on its own event loop: ``gcs.uplink.thread``):
vehicles added after it opened (``add``) are connected (each connection URL once) and looked for in the
background; a vehicle once discovered is kept, with a watch on its heartbeats (``links``), so later
operations find it at once; once told to ``follow``, each system's telemetry is followed too
(``gcs.uplink.telemetry``, ``telemetry``). ``async with`` opens the fleet and waits up to
``discovery_timeout_s`` for the vehicles it was given; ``open`` only connects.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Awaitable, Callable, Iterable, Mapping, Sequence
from types import TracebackType

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk, MavsdkConnectionError, System

from gcs.config.fleet import VehicleConfig
from gcs.config.uplink import UploadOptions
from gcs.errors import ConfigError
from gcs.mavsdk_log import route_mavsdk_logs
from gcs.mission.items import MissionType, VehicleMission
from gcs.uplink.client import MissionClient
from gcs.uplink.commands import clear_vehicle, download_plan, start_vehicle
from gcs.uplink.discovery import Tracker
from gcs.uplink.errors import MissionDownloadError, VehicleConnectError
from gcs.uplink.links import LinkState
from gcs.uplink.reasons import REASONS
from gcs.uplink.results import Stage, VehicleResult
from gcs.uplink.telemetry import TelemetryWatch, VehicleTelemetry
from gcs.uplink.timing import UploadTiming
from gcs.uplink.transfer import Progress, VehicleUpload

logger = logging.getLogger(__name__)


class Fleet:
    """Async context manager owning the MAVSDK instance; see the module docstring.

    ``vehicles`` (by uav_id) and ``links()`` may be read from other threads; everything else runs on the
    event loop the fleet was opened on.
    """

    def __init__(self, vehicles: Sequence[VehicleConfig], options: UploadOptions) -> None:
        _check_fleet(vehicles)
        self.options = options
        self.vehicles: dict[str, VehicleConfig] = {v.uav_id: v for v in vehicles}  # replaced, never changed
        self.connections = 0  # connection URLs opened
        self.connect_attempts = 0
        self._sdk: Mavsdk | None = None
        self._tracker: Tracker | None = None
        self._urls: dict[str, str] = {}  # connection URL -> "" (open) or why it could not be opened
        self._since_s: dict[str, float] = {}  # uav_id -> when its connection was open (discovery window start)
        self._clients: dict[int, MissionClient] = {}  # by system id
        self._busy: dict[int | str, asyncio.Lock] = {}  # one operation per vehicle (system id) at a time
        self._follow_rate_hz: float | None = None  # following telemetry (``follow``) at this position rate
        self._telemetry: dict[int, TelemetryWatch] = {}  # by system id; replaced, never changed in place

    # --- lifecycle ---------------------------------------------------------------------------------
    async def __aenter__(self) -> Fleet:
        errors = await self.open()
        try:
            if errors:
                raise errors[0]
            missing = await self.discover(self.options.discovery_timeout_s)
        except BaseException:
            await self.close()
            raise
        if missing:
            logger.warning("vehicles not available: %s", ", ".join(sorted(missing)))
        return self

    async def __aexit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        await self.close()

    async def open(self) -> list[VehicleConnectError]:
        """Create the MAVSDK instance, connect the vehicles' URLs and start looking for them (no wait);
        the connections that could not be opened (retried by later operations)."""
        route_mavsdk_logs()
        self._sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        self._tracker = Tracker(self._sdk, self.options.heartbeat_timeout_s, self._on_found)
        self._tracker.start()
        vehicles = list(self.vehicles.values())
        self._tracker.want(v.system_id for v in vehicles)
        return await self._connect(vehicles)

    async def close(self) -> None:
        if self._tracker is not None:
            await self._tracker.stop()
            self._tracker = None
        self._clients.clear()
        self._telemetry = {}
        if self._sdk is not None:
            self._sdk.destroy()
            self._sdk = None

    async def add(self, vehicles: Iterable[VehicleConfig]) -> list[VehicleConnectError]:
        """Vehicles to use from now on (a uav_id already known takes the new configuration): their URLs are
        connected unless open already, and they are looked for in the background. The connection errors."""
        vehicles = list(vehicles)
        latest = {v.uav_id: v for v in vehicles}
        new = {uav_id: v for uav_id, v in latest.items() if self.vehicles.get(uav_id) != v}
        for uav_id in new:
            self._since_s.pop(uav_id, None)  # its discovery window starts again
        if new:
            self.vehicles = {**self.vehicles, **new}
        self._found().want(v.system_id for v in vehicles)
        return await self._connect(vehicles)

    async def _connect(self, vehicles: Iterable[VehicleConfig]) -> list[VehicleConnectError]:
        """Open each URL not open yet (one that failed before is tried again); the errors."""
        vehicles = list(vehicles)
        errors = []
        for url in dict.fromkeys(v.connection_url for v in vehicles):
            if self._urls.get(url) == "":
                continue
            self.connect_attempts += 1
            try:
                await self._mavsdk().add_any_connection(url)
            except MavsdkConnectionError as err:
                users = ", ".join(uid for uid, v in self.vehicles.items() if v.connection_url == url)
                self._urls[url] = f"{url}: {err}"
                errors.append(VehicleConnectError(users, "connect", "CONNECTION_FAILED", self._urls[url]))
                logger.warning("cannot open %s (for %s): %s", url, users, err)
                continue
            self._urls[url] = ""
            self.connections += 1
        now_s = time.monotonic()
        for v in vehicles:
            if self._urls.get(v.connection_url) == "":
                self._since_s.setdefault(v.uav_id, now_s)
        return errors

    def _mavsdk(self) -> Mavsdk:
        if self._sdk is None:
            raise RuntimeError("Fleet is not open: use 'async with Fleet(...) as fleet'")
        return self._sdk

    def _found(self) -> Tracker:
        if self._tracker is None:
            raise RuntimeError("Fleet is not open: use 'async with Fleet(...) as fleet'")
        return self._tracker

    # --- telemetry ---------------------------------------------------------------------------------
    def follow(self, position_rate_hz: float) -> None:
        """Follow the telemetry of every system discovered, from now on (``gcs.uplink.telemetry``); position is
        asked for at ``position_rate_hz``. On the fleet's loop."""
        self._follow_rate_hz = position_rate_hz
        sightings = self._tracker.sightings if self._tracker is not None else {}
        for system_id, sighting in sightings.items():
            self._on_found(system_id, sighting.system)

    def _on_found(self, system_id: int, system: System) -> None:
        if self._follow_rate_hz is None or system_id in self._telemetry:
            return
        self._telemetry = {**self._telemetry, system_id: TelemetryWatch(system, self._follow_rate_hz)}
        logger.info("following the telemetry of system %d", system_id)

    def telemetry(self) -> dict[str, VehicleTelemetry]:
        """The latest telemetry of every vehicle followed, by uav_id (any thread)."""
        watches, vehicles = self._telemetry, self.vehicles
        now_s = time.monotonic()
        return {u: watches[v.system_id].snapshot(now_s) for u, v in vehicles.items() if v.system_id in watches}

    # --- what the fleet knows ---------------------------------------------------------------------
    @property
    def sdk(self) -> Mavsdk:
        """The one MAVSDK instance (for as long as the fleet is open)."""
        return self._mavsdk()

    @property
    def discoveries(self) -> int:
        """Systems discovered so far (each once, however many operations follow)."""
        return self._tracker.discoveries if self._tracker is not None else 0

    @property
    def discovered(self) -> frozenset[str]:
        """uav_ids whose autopilot has been heard (and matches the configured autopilot)."""
        sightings = self._tracker.sightings if self._tracker is not None else {}
        return frozenset(
            uid
            for uid, v in self.vehicles.items()
            if v.system_id in sightings and sightings[v.system_id].autopilot == v.autopilot
        )

    def links(self) -> dict[int, LinkState]:
        """Every system heard since the fleet opened, by system id, from its heartbeats (any thread)."""
        tracker = self._tracker
        return tracker.links() if tracker is not None else {}

    async def discover(self, timeout_s: float, uav_ids: Iterable[str] | None = None) -> frozenset[str]:
        """Wait up to ``timeout_s`` for the vehicles (default: all) not yet found; the uav_ids still missing."""
        ids = [u for u in self._ids(uav_ids) if u in self.vehicles]
        missing = [u for u in ids if u not in self.discovered]
        if missing:
            await self._found().wait((self.vehicles[u].system_id for u in missing), timeout_s)
        return frozenset(ids) - self.discovered

    async def _discover_targets(self, uav_ids: Iterable[str]) -> float:
        """Wait for the targets not found yet, each until ``discovery_timeout_s`` after its URL opened
        (no wait once that has passed, or when all are known); the seconds waited."""
        now_s = time.monotonic()
        missing = [u for u in uav_ids if u in self.vehicles and u not in self.discovered and u in self._since_s]
        if not missing:
            return 0.0
        until_s = max(self._since_s[u] for u in missing) + self.options.discovery_timeout_s
        if until_s <= now_s:
            return 0.0
        await self.discover(until_s - now_s, missing)
        return time.monotonic() - now_s

    async def _connect_targets(self, uav_ids: Iterable[str], vehicles: Iterable[VehicleConfig]) -> float:
        """Add ``vehicles``, then open the targets' URLs not open yet (one that failed is tried again);
        the seconds it took (0 when every URL was open already)."""
        started_s, attempts = time.monotonic(), self.connect_attempts
        given = list(vehicles)
        await self.add(given)
        named = {v.uav_id for v in given}
        await self._connect([self.vehicles[u] for u in uav_ids if u in self.vehicles and u not in named])
        return time.monotonic() - started_s if self.connect_attempts != attempts else 0.0

    # --- operations on many vehicles ------------------------------------------------------------
    async def upload(
        self, missions: Mapping[str, VehicleMission], progress: Progress | None = None
    ) -> dict[str, VehicleResult]:
        """Upload (and verify) every vehicle's mission, fence and rally, all vehicles concurrently."""
        results, _ = await self.upload_timed(missions, progress)
        return results

    async def upload_timed(
        self,
        missions: Mapping[str, VehicleMission],
        progress: Progress | None = None,
        vehicles: Iterable[VehicleConfig] = (),
    ) -> tuple[dict[str, VehicleResult], UploadTiming]:
        """``upload``, and where its time went (connect, discovery, each vehicle's upload and verify).
        ``vehicles``: the targets' configurations, added first (see ``add``)."""
        started_s = time.monotonic()
        targets = list(missions)
        connect_s = await self._connect_targets(targets, vehicles)
        discovery_s = await self._discover_targets(targets)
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

        results = await self._for_each(targets, one, Stage.UPLOAD_MISSION, timed_out)
        each = {uav_id: job.timing() for uav_id, job in jobs.items()}
        return results, UploadTiming(connect_s, discovery_s, time.monotonic() - started_s, each)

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
        """Arm each vehicle and switch it to its mission flight mode, so it flies the mission it holds (what a
        ground station's "start mission" does: PX4 and ArduPilot fly only when armed)."""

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
        async with self._lock(uav_id):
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

    def _lock(self, uav_id: str) -> asyncio.Lock:
        """The vehicle's lock: one per system id, since two uav_ids may name one aircraft."""
        vehicle = self.vehicles.get(uav_id)
        return self._busy.setdefault(vehicle.system_id if vehicle is not None else uav_id, asyncio.Lock())

    def _check_targets(self, uav_ids: Sequence[str]) -> None:
        system_ids = [self.vehicles[u].system_id for u in dict.fromkeys(uav_ids) if u in self.vehicles]
        if len(set(system_ids)) != len(system_ids):
            raise ConfigError("fleet", f"one MAVSDK instance tells vehicles apart by system_id; got {system_ids}")

    async def _client(self, uav_id: str) -> MissionClient | VehicleResult:
        """The vehicle's client, or the failed result saying why there is none."""
        vehicle = self.vehicles.get(uav_id)
        if vehicle is None:
            return _failed(uav_id, Stage.DISCOVER, "NOT_IN_FLEET", f"known vehicles: {sorted(self.vehicles)}")
        problem = self._urls.get(vehicle.connection_url)
        if problem:
            return _failed(uav_id, Stage.DISCOVER, "CONNECTION_FAILED", problem)
        tracker = self._found()
        if not tracker.identified(vehicle.system_id):
            await tracker.scan()  # one more look: it may have come up since
        sighting = tracker.sightings.get(vehicle.system_id)
        if sighting is not None and sighting.autopilot == vehicle.autopilot:
            client = self._clients.get(vehicle.system_id)
            if client is None:
                client = MissionClient(sighting.system, vehicle.system_id, sighting.autopilot, self.options)
                self._clients[vehicle.system_id] = client
            return client
        if sighting is not None and sighting.identified:
            return _failed(
                uav_id,
                Stage.DISCOVER,
                "AUTOPILOT_MISMATCH",
                f"configured as {vehicle.autopilot}, but system id {vehicle.system_id} reports {sighting.autopilot}",
            )
        return _failed(
            uav_id,
            Stage.DISCOVER,
            "NOT_DISCOVERED",
            f"no autopilot heartbeat from system id {vehicle.system_id} on {vehicle.connection_url} "
            f"within {self.options.discovery_timeout_s:.0f} s (heard system ids: {sorted(tracker.sightings)})",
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
        self._check_targets(ids)
        limit_s = self.options.vehicle_timeout_s

        async def serialised(uav_id: str) -> VehicleResult:
            async with self._lock(uav_id):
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
