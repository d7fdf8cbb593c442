"""Finding the vehicles among the systems MAVSDK has heard (by MAVLink system id), and keeping them.

``Tracker`` keeps every autopilot system from its first sighting on, with a watch on its heartbeats
(``gcs.uplink.links``): a vehicle is discovered once per ``Fleet``, however many operations follow. While
a wanted system id is missing (or has not yet said which autopilot it is), a background task on the
fleet's event loop looks again every ``POLL_INTERVAL_S``; once all are found it sleeps until another is
wanted. Polling (rather than ``on_new_system``) also catches an autopilot component announced after its
system, and waits for its type: MAVSDK may know the component (from any message of component 1) before
a HEARTBEAT has said which autopilot it is.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace

from mavsdk.asyncio import Autopilot, Mavsdk, System

from gcs.uplink.links import HeartbeatWatch, LinkState

logger = logging.getLogger(__name__)

POLL_INTERVAL_S = 0.1
AUTOPILOT_NAMES = {Autopilot.PX4: "px4", Autopilot.ARDUPILOT: "ardupilot"}


@dataclass(frozen=True, slots=True)
class Found:
    system: System
    autopilot: str  # "px4", "ardupilot", or MAVSDK's name for anything else ("unknown", "generic")

    @property
    def identified(self) -> bool:
        return self.autopilot in AUTOPILOT_NAMES.values()


@dataclass(frozen=True, slots=True)
class Sighting:
    """A system the tracker keeps: the first ``System`` handle MAVSDK gave for it, and its heartbeats."""

    system: System
    autopilot: str
    heartbeat: HeartbeatWatch

    @property
    def identified(self) -> bool:
        return self.autopilot in AUTOPILOT_NAMES.values()


async def scan_autopilots(sdk: Mavsdk) -> dict[int, Found]:
    """Every system MAVSDK knows that has an autopilot component, by system id."""
    found: dict[int, Found] = {}
    for system in await sdk.get_systems():
        if await system.has_autopilot():
            kind = await system.autopilot_type()
            name = AUTOPILOT_NAMES.get(kind, str(getattr(kind, "name", kind)).lower())
            found[await system.get_system_id()] = Found(system, name)
    return found


class Tracker:
    """The autopilot systems of one ``Mavsdk`` instance, found in the background and kept.

    Runs on the fleet's event loop; ``links`` and ``sightings`` may be read from any thread (the dict is
    replaced, never changed in place). ``discoveries`` counts systems seen for the first time; ``on_found``, if
    given, is called (on the fleet's loop) with each system id and its ``System`` when first seen.
    """

    def __init__(
        self, sdk: Mavsdk, heartbeat_timeout_s: float, on_found: Callable[[int, System], None] | None = None
    ) -> None:
        self._sdk = sdk
        self._on_found = on_found
        self.heartbeat_timeout_s = heartbeat_timeout_s
        self.sightings: dict[int, Sighting] = {}
        self.discoveries = 0
        self._wanted: set[int] = set()
        self._wake = asyncio.Event()
        self._scanned: asyncio.Future[None] = asyncio.get_running_loop().create_future()
        self._scanning = asyncio.Lock()  # one scan at a time: each system gets one sighting
        self._task: asyncio.Task[None] | None = None

    def start(self) -> None:
        self._task = asyncio.get_running_loop().create_task(self._run(), name="fleet-discovery")

    async def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._task
            self._task = None

    def want(self, system_ids: Iterable[int]) -> None:
        """Look for these system ids (until found) from now on."""
        self._wanted.update(system_ids)
        self._wake.set()

    def identified(self, system_id: int) -> bool:
        sighting = self.sightings.get(system_id)
        return sighting is not None and sighting.identified

    async def wait(self, system_ids: Iterable[int], timeout_s: float) -> None:
        """Until every one of ``system_ids`` is identified, or ``timeout_s`` passes."""
        ids = set(system_ids)
        self.want(ids)
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout_s
        while not all(self.identified(s) for s in ids):
            remaining_s = deadline - loop.time()
            if remaining_s <= 0:
                return
            await asyncio.wait({self._scanned}, timeout=remaining_s)

    async def scan(self) -> None:
        """One look at every system MAVSDK knows: new ones are kept, unidentified ones looked at again."""
        async with self._scanning:
            await self._scan()

    async def _scan(self) -> None:
        heard = await scan_autopilots(self._sdk)
        seen = dict(self.sightings)
        for system_id, found in heard.items():
            known = seen.get(system_id)
            if known is None:
                watch = HeartbeatWatch(found.system, await found.system.is_connected())
                seen[system_id] = Sighting(found.system, found.autopilot, watch)
                self.discoveries += 1
                logger.info("discovered system %d (%s)", system_id, found.autopilot)
                if self._on_found is not None:
                    self._on_found(system_id, found.system)
            elif not known.identified and found.identified:
                seen[system_id] = replace(known, autopilot=found.autopilot)
        self.sightings = seen
        scanned, self._scanned = self._scanned, asyncio.get_running_loop().create_future()
        scanned.set_result(None)

    def links(self) -> dict[int, LinkState]:
        """Every kept system's link now, by system id (from any thread)."""
        now_s = time.monotonic()
        timeout_s = self.heartbeat_timeout_s
        return {sid: s.heartbeat.state(sid, s.autopilot, timeout_s, now_s) for sid, s in self.sightings.items()}

    async def _run(self) -> None:
        while True:
            if all(self.identified(s) for s in self._wanted):
                self._wake.clear()
                await self._wake.wait()
                continue
            try:
                await self.scan()
            except Exception:  # MAVSDK hiccup: log it and look again next time
                logger.exception("scanning for vehicles failed")
            await asyncio.sleep(POLL_INTERVAL_S)
