"""Putting one VehicleMission on one vehicle: upload each plan with retries, then download and compare.

Losses within a transfer are mended by the transfer client itself (``gcs.uplink.protocol``); what is
left for this layer is a transfer the vehicle or the link ended (a NACK, a busy vehicle, a fade longer
than the silence timeout), which is retried whole, up to ``upload_attempts`` times. A transfer that
ended without the vehicle's ACCEPTED may still have completed on the vehicle (``MAYBE_DONE``: the final
MISSION_ACK is a packet like any other): an ``UNCONFIRMED`` upload (every item went out, the vehicle did
not confirm) is checked by download right away, a timed-out one only after the last attempt (it was
most likely cut short). Nothing is reported ok unless the plan downloaded back equals the plan sent
(when verification is on).
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Awaitable, Callable, Sequence
from dataclasses import dataclass

from gcs.config.uplink import UploadOptions
from gcs.mission.items import MissionType, RawItem, VehicleMission
from gcs.uplink.client import MissionClient, Transfer
from gcs.uplink.commands import make_empty
from gcs.uplink.compare import compare_plan
from gcs.uplink.reasons import ITEM_NACKS, MAYBE_DONE, PERMANENT, REASONS
from gcs.uplink.results import KIND_NAMES, UPLOAD_STAGES, VERIFY_STAGES, Stage, VehicleResult
from gcs.uplink.timing import VehicleTiming
from gcs.uplink.validate import plan_problem

logger = logging.getLogger(__name__)

Progress = Callable[[str, str, float], None]  # (uav_id, stage, fraction 0..1), called on the event loop


@dataclass(frozen=True, slots=True)
class _Failure:
    stage: Stage
    reason: str
    detail: str
    item_seq: int | None = None


class VehicleUpload:
    """One vehicle, one mission: the retry policy and the verification."""

    def __init__(
        self, uav_id: str, autopilot: str, client: MissionClient, options: UploadOptions, progress: Progress | None
    ) -> None:
        self.uav_id, self.autopilot, self.client = uav_id, autopilot, client
        self.options, self.progress = options, progress
        self.attempts = 0
        self.stage = Stage.UPLOAD_MISSION  # the stage being worked on
        self.verified: dict[str, int] = {}
        self.stage_s = {"upload": 0.0, "verify": 0.0}  # time spent per stage (see ``timing``)
        self._started = time.monotonic()

    async def run(self, mission: VehicleMission) -> VehicleResult:
        failure = self._check_locally(mission)
        if failure is None:
            failure = await self._put_all(mission)
        return self._result(failure)

    async def _put_all(self, mission: VehicleMission) -> _Failure | None:
        """Upload every non-empty plan, then verify them, then make sure the empty ones are empty."""
        plans: list[tuple[int, tuple[RawItem, ...]]] = [
            (MissionType.MISSION, mission.mission),
            (MissionType.FENCE, mission.fence),
            (MissionType.RALLY, mission.rally),
        ]
        uploaded = [(kind, items) for kind, items in plans if items]
        failure = await self._timed("upload", self._upload_all(uploaded))
        if failure is None and self.options.verify:
            failure = await self._timed("verify", self._verify_all(uploaded))
        if failure is None and self.options.replace_empty:
            failure = await self._timed("verify", self._ensure_all_empty(plans))
        return failure

    async def _timed(self, stage: str, work: Awaitable[_Failure | None]) -> _Failure | None:
        started_s = time.monotonic()
        try:
            return await work
        finally:  # also when the vehicle's time bound cancels the work
            self.stage_s[stage] += time.monotonic() - started_s

    async def _upload_all(self, plans: Sequence[tuple[int, Sequence[RawItem]]]) -> _Failure | None:
        for kind, items in plans:
            failure = await self._upload(kind, items)
            if failure is not None:
                return failure
        return None

    async def _ensure_all_empty(self, plans: Sequence[tuple[int, Sequence[RawItem]]]) -> _Failure | None:
        for kind, items in plans:
            failure = None if items else await self._ensure_empty(kind)
            if failure is not None:
                return failure
        return None

    async def _ensure_empty(self, kind: int) -> _Failure | None:
        """The plan has no items of ``kind``: make sure the vehicle holds none from an earlier plan."""
        self._report(VERIFY_STAGES[kind], 0.0)
        outcome = await make_empty(self.uav_id, self.autopilot, self.client, self.options, kind, clear_first=False)
        self.attempts += outcome.tries
        if not outcome.ok:
            return _Failure(outcome.stage, outcome.result, outcome.detail)
        self.verified[KIND_NAMES[kind]] = 0
        self._report(VERIFY_STAGES[kind], 1.0)
        return None

    def _check_locally(self, mission: VehicleMission) -> _Failure | None:
        if not mission.mission:
            return _Failure(Stage.UPLOAD_MISSION, "EMPTY_MISSION", "the mission has no items (use clear instead)")
        for kind, items in ((0, mission.mission), (1, mission.fence), (2, mission.rally)):
            problem = plan_problem(kind, items)
            if problem is not None:
                return _Failure(UPLOAD_STAGES[kind], "INVALID_PLAN", problem.text, problem.seq)
        return None

    async def _upload(self, kind: int, items: Sequence[RawItem]) -> _Failure | None:
        stage = UPLOAD_STAGES[kind]
        self._report(stage, 0.0)
        transfer = Transfer("UNKNOWN")
        for attempt in range(1, self.options.upload_attempts + 1):
            self.attempts += 1
            budget_s = self.options.transfer_budget_s(len(items))
            transfer = await self.client.upload(kind, items, budget_s, self._sink(stage))
            if transfer.ok:
                self._report(stage, 1.0)
                return None
            logger.info("%s: %s attempt %d: %s %s", self.uav_id, stage, attempt, transfer.result, transfer.note)
            if transfer.result in PERMANENT:
                break
            if not await self._connected():
                return self._failure(stage, "DISCONNECTED", transfer, len(items))
            if transfer.result == "UNCONFIRMED" and self.options.verify and await self._holds(kind, items, stage):
                return None  # the vehicle holds exactly the plan: only the final ACK was lost
            if attempt < self.options.upload_attempts:
                await asyncio.sleep(self.options.retry_delay_s * attempt)
        if transfer.result in MAYBE_DONE - {"UNCONFIRMED"} and self.options.verify:
            if await self._holds(kind, items, stage):  # the last try timed out, yet may have completed
                return None
        return self._failure(stage, transfer.result, transfer, len(items))

    def _failure(self, stage: Stage, reason: str, transfer: Transfer, n_items: int) -> _Failure:
        detail = REASONS.get(reason, reason)
        if transfer.note:
            detail = f"{detail} ({transfer.note})"
        if reason != transfer.result:
            detail = f"{detail}; last transfer: {transfer.result}"
        if reason == "TOO_MANY_MISSION_ITEMS":
            detail = f"{detail}; the plan has {n_items} items"
        item = transfer.last_item_sent if reason in ITEM_NACKS | {"TIMEOUT"} else None
        return _Failure(stage, reason, detail, item)

    async def _holds(self, kind: int, items: Sequence[RawItem], stage: Stage) -> bool:
        """The upload ended unconfirmed: maybe only the final ACK was lost. True only if it verifies."""
        if await self._verify(kind, items) is not None:
            return False
        logger.info("%s: %s was not confirmed, but the vehicle holds the full plan", self.uav_id, stage)
        self._report(stage, 1.0)
        return True

    async def _verify_all(self, plans: Sequence[tuple[int, Sequence[RawItem]]]) -> _Failure | None:
        for kind, items in plans:
            if KIND_NAMES[kind] in self.verified:
                continue
            failure = await self._verify(kind, items)
            if failure is not None:
                return failure
        return None

    async def _verify(self, kind: int, items: Sequence[RawItem]) -> _Failure | None:
        stage = VERIFY_STAGES[kind]
        self._report(stage, 0.0)
        transfer = Transfer("UNKNOWN")
        for attempt in range(1, self.options.verify_attempts + 1):
            self.attempts += 1
            transfer = await self.client.download(kind, self.options.transfer_budget_s(len(items)))
            if transfer.ok:
                return self._compare(stage, kind, items, transfer.items)
            logger.info("%s: %s attempt %d: %s", self.uav_id, stage, attempt, transfer.result)
            if transfer.result in PERMANENT or not await self._connected():
                break
            if attempt < self.options.verify_attempts:
                await asyncio.sleep(self.options.retry_delay_s * attempt)
        reason = transfer.result if await self._connected() else "DISCONNECTED"
        return _Failure(stage, reason, REASONS.get(reason, reason))

    def _compare(self, stage: Stage, kind: int, sent: Sequence[RawItem], got: Sequence[RawItem]) -> _Failure | None:
        mismatch = compare_plan(sent, got, self.autopilot, kind)
        if mismatch is None:
            self.verified[KIND_NAMES[kind]] = len(sent)
            self._report(stage, 1.0)
            return None
        detail = f"the vehicle holds a different plan: {mismatch}"
        return _Failure(stage, "VERIFY_MISMATCH", detail, mismatch.seq)

    async def _connected(self) -> bool:
        """Whether the vehicle is (or, within the reconnect timeout, comes back) online."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + self.options.reconnect_timeout_s
        while not await self.client.is_connected():
            if loop.time() >= deadline:
                return False
            await asyncio.sleep(0.2)
        return True

    def _sink(self, stage: Stage) -> Callable[[float], None]:
        return lambda fraction: self._report(stage, fraction)

    def _report(self, stage: Stage, fraction: float) -> None:
        self.stage = stage
        if self.progress is None:
            return
        try:
            self.progress(self.uav_id, str(stage), fraction)
        except Exception:  # a broken progress display must not break an upload
            logger.exception("progress callback failed for %s", self.uav_id)

    def timing(self) -> VehicleTiming:
        """Where this vehicle's time went so far."""
        total_s = time.monotonic() - self._started
        return VehicleTiming(self.stage_s["upload"], self.stage_s["verify"], total_s)

    def timed_out(self, limit_s: float) -> VehicleResult:
        """The result when the caller's time bound ended this upload."""
        detail = f"gave up after {limit_s:.0f} s (vehicle_timeout_s)"
        return self._result(_Failure(self.stage, "GCS_TIMEOUT", detail))

    def _result(self, failure: _Failure | None) -> VehicleResult:
        elapsed_s = time.monotonic() - self._started
        if failure is None:
            self._report(Stage.DONE, 1.0)
            return VehicleResult(
                self.uav_id, True, Stage.DONE, attempts=self.attempts, elapsed_s=elapsed_s, verified=dict(self.verified)
            )
        return VehicleResult(
            self.uav_id,
            False,
            failure.stage,
            failure.reason,
            failure.detail,
            failure.item_seq,
            self.attempts,
            elapsed_s,
            dict(self.verified),
        )
