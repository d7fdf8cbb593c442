"""Clear and start on one vehicle, with the same retry policy as uploads.

A clear is checked by downloading the plan back: empty, except ArduPilot's mission, which always
keeps home as item 0 (MAVSDK clears an ArduPilot mission by uploading that one item).
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Awaitable, Callable, Sequence
from dataclasses import dataclass

from gcs.config.uplink import UploadOptions
from gcs.mission.items import MissionType
from gcs.uplink.client import MissionClient, Transfer
from gcs.uplink.reasons import PERMANENT, REASONS
from gcs.uplink.results import KIND_NAMES, VERIFY_STAGES, Stage, VehicleResult

logger = logging.getLogger(__name__)

COMMAND_TIMEOUT_S = 10.0
DOWNLOAD_BUDGET_ITEMS = 1000  # a download of unknown length is bounded as if it had this many items


@dataclass(frozen=True, slots=True)
class Emptied:
    """Outcome of emptying one plan type: ``result`` is SUCCESS or why not."""

    result: str
    stage: Stage
    tries: int
    detail: str = ""
    left: int = 0  # items the vehicle still reports (ArduPilot mission: home)

    @property
    def ok(self) -> bool:
        return self.result == "SUCCESS"


async def retrying(call: Callable[[], Awaitable[str]], options: UploadOptions, label: str) -> tuple[str, int]:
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


async def make_empty(
    uav_id: str, autopilot: str, client: MissionClient, options: UploadOptions, kind: int, clear_first: bool
) -> Emptied:
    """Leave the vehicle without a plan of ``kind``, checked by download.

    With ``clear_first`` false, the vehicle is asked first and only cleared if it holds something.
    """
    tries = 0
    if clear_first:
        result, tries = await retrying(lambda: _clear(client, kind), options, f"{uav_id}: clear {KIND_NAMES[kind]}")
        if result != "SUCCESS":
            return Emptied(result, Stage.CLEAR, tries, REASONS.get(result, result))
    download, more = await download_plan(client, kind, options)
    tries += more
    if not download.ok:
        return Emptied(download.result, VERIFY_STAGES[kind], tries, REASONS.get(download.result, download.result))
    left = len(download.items) - (1 if autopilot == "ardupilot" and kind == MissionType.MISSION else 0)
    if left <= 0:
        return Emptied("SUCCESS", Stage.DONE, tries, left=len(download.items))
    if not clear_first:
        again = await make_empty(uav_id, autopilot, client, options, kind, clear_first=True)
        return Emptied(again.result, again.stage, tries + again.tries, again.detail, again.left)
    detail = f"the vehicle still holds {left} {KIND_NAMES[kind]} items after the clear"
    return Emptied("VERIFY_MISMATCH", VERIFY_STAGES[kind], tries, detail, left)


async def _clear(client: MissionClient, kind: int) -> str:
    if kind == MissionType.MISSION:
        return await client.clear_mission(COMMAND_TIMEOUT_S)
    return await client.clear_plan(kind, COMMAND_TIMEOUT_S)


async def clear_vehicle(
    uav_id: str, autopilot: str, client: MissionClient, options: UploadOptions, kinds: Sequence[int]
) -> VehicleResult:
    started = time.monotonic()
    tries, verified = 0, dict[str, int]()
    for kind in kinds:
        outcome = await make_empty(uav_id, autopilot, client, options, kind, clear_first=True)
        tries += outcome.tries
        if not outcome.ok:
            return VehicleResult(
                uav_id,
                False,
                outcome.stage,
                outcome.result,
                outcome.detail,
                None,
                tries,
                time.monotonic() - started,
                verified,
            )
        verified[KIND_NAMES[kind]] = outcome.left
    return VehicleResult(
        uav_id, True, Stage.DONE, attempts=tries, elapsed_s=time.monotonic() - started, verified=verified
    )


async def start_vehicle(uav_id: str, client: MissionClient, options: UploadOptions) -> VehicleResult:
    """Arm the vehicle, then switch it to its mission mode (PX4 and ArduPilot fly only when armed); a refused
    arm (no mission, a failed pre-arm check, an empty battery) stops there, at the ``arm`` stage."""
    started = time.monotonic()
    armed, arm_tries = await retrying(lambda: client.arm(COMMAND_TIMEOUT_S), options, f"{uav_id}: arm")
    if armed != "SUCCESS":
        reason = REASONS.get(armed, "the vehicle refused to arm (pre-arm checks, no mission or a low battery?)")
        return VehicleResult(uav_id, False, Stage.ARM, armed, reason, None, arm_tries, time.monotonic() - started)
    result, tries = await retrying(lambda: client.start_mission(COMMAND_TIMEOUT_S), options, f"{uav_id}: start")
    elapsed_s = time.monotonic() - started
    if result != "SUCCESS":
        return VehicleResult(uav_id, False, Stage.START, result, REASONS.get(result, result), None, tries, elapsed_s)
    return VehicleResult(uav_id, True, Stage.DONE, attempts=arm_tries + tries, elapsed_s=elapsed_s)
