"""Finding the configured vehicles among the systems MAVSDK has heard (by MAVLink system id)."""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Iterable
from dataclasses import dataclass

from mavsdk.asyncio import Autopilot, Mavsdk, System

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


async def scan_autopilots(sdk: Mavsdk) -> dict[int, Found]:
    """Every system MAVSDK knows that has an autopilot component, by system id."""
    found: dict[int, Found] = {}
    for system in await sdk.get_systems():
        if await system.has_autopilot():
            kind = await system.autopilot_type()
            name = AUTOPILOT_NAMES.get(kind, str(getattr(kind, "name", kind)).lower())
            found[await system.get_system_id()] = Found(system, name)
    return found


async def wait_for_systems(sdk: Mavsdk, system_ids: Iterable[int], timeout_s: float) -> dict[int, Found]:
    """Poll until every id in ``system_ids`` has an identified autopilot, or ``timeout_s`` passes.

    Polling (rather than ``on_new_system``) also catches an autopilot component announced after its
    system, and waits for its type: MAVSDK may know the component (from any message of component 1)
    before a HEARTBEAT has said which autopilot it is.
    """
    wanted = set(system_ids)
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout_s
    found = await scan_autopilots(sdk)
    while not _complete(found, wanted) and loop.time() < deadline:
        await asyncio.sleep(min(POLL_INTERVAL_S, max(0.0, deadline - loop.time())))
        found = await scan_autopilots(sdk)
    return {sid: f for sid, f in found.items() if sid in wanted}


def _complete(found: dict[int, Found], wanted: set[int]) -> bool:
    return all(sid in found and found[sid].identified for sid in wanted)
