"""Clear and start on one vehicle, with the same retry policy as uploads.

A clear is verified by downloading the mission back: empty on PX4, home only (one item) on ArduPilot,
where MAVSDK clears by uploading a one-item mission and seq 0 is always home.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Awaitable, Callable

from gcs.mission_items import MissionType
from gcs.uplink.client import MissionClient, Transfer
from gcs.uplink.options import UploadOptions
from gcs.uplink.results import Stage, VehicleResult
from gcs.uplink.transfer import PERMANENT, REASONS

logger = logging.getLogger(__name__)

COMMAND_TIMEOUT_S = 10.0
DOWNLOAD_BUDGET_ITEMS = 100  # a download of unknown length: bound it as if it had this many items


async def _retrying(call: Callable[[], Awaitable[str]], options: UploadOptions, label: str) -> tuple[str, int]:
    """Run ``call`` until it answers SUCCESS or a permanent result; (last result, tries)."""
    result = "UNKNOWN"
    for attempt in range(1, options.upload_attempts + 1):
        result = await call()
        if result == "SUCCESS" or result in PERMANENT:
            return result, attempt
        logger.info("%s attempt %d: %s", label, attempt, result)
        if attempt < options.upload_attempts:
            await asyncio.sleep(options.retry_delay_s * attempt)
    return result, options.upload_attempts


async def clear_vehicle(uav_id: str, autopilot: str, client: MissionClient, options: UploadOptions) -> VehicleResult:
    started = time.monotonic()
    result, tries = await _retrying(lambda: client.clear_mission(COMMAND_TIMEOUT_S), options, f"{uav_id}: clear")
    if result != "SUCCESS":
        return _failed(uav_id, Stage.CLEAR, result, tries, started)
    download, more = await download_plan(client, MissionType.MISSION, options)
    tries += more
    if not download.ok:
        return _failed(uav_id, Stage.VERIFY_MISSION, download.result, tries, started)
    left = len(download.items) - (1 if autopilot == "ardupilot" else 0)
    if left > 0:
        detail = f"the vehicle still holds {left} mission items after the clear"
        return VehicleResult(
            uav_id, False, Stage.VERIFY_MISSION, "VERIFY_MISMATCH", detail, None, tries, time.monotonic() - started
        )
    return VehicleResult(
        uav_id,
        True,
        Stage.DONE,
        attempts=tries,
        elapsed_s=time.monotonic() - started,
        verified={"mission": len(download.items)},
    )


async def start_vehicle(uav_id: str, client: MissionClient, options: UploadOptions) -> VehicleResult:
    started = time.monotonic()
    result, tries = await _retrying(lambda: client.start_mission(COMMAND_TIMEOUT_S), options, f"{uav_id}: start")
    if result != "SUCCESS":
        return _failed(uav_id, Stage.START, result, tries, started)
    return VehicleResult(uav_id, True, Stage.DONE, attempts=tries, elapsed_s=time.monotonic() - started)


async def download_plan(client: MissionClient, mission_type: int, options: UploadOptions) -> tuple[Transfer, int]:
    """Download one plan type, retrying like a verification; (last transfer, tries)."""
    transfer = Transfer("UNKNOWN")
    budget_s = options.transfer_budget_s(DOWNLOAD_BUDGET_ITEMS)
    for attempt in range(1, options.verify_attempts + 1):
        transfer = await client.download(mission_type, budget_s)
        if transfer.ok or transfer.result in PERMANENT:
            return transfer, attempt
        if attempt < options.verify_attempts:
            await asyncio.sleep(options.retry_delay_s * attempt)
    return transfer, options.verify_attempts


def _failed(uav_id: str, stage: Stage, result: str, tries: int, started: float) -> VehicleResult:
    return VehicleResult(
        uav_id, False, stage, result, REASONS.get(result, result), None, tries, time.monotonic() - started
    )
