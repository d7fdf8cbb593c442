"""One vehicle's mission transfers over MAVSDK 4.x, as awaitables (the only module using its plugins).

MAVSDK's asyncio wrapper (``MissionRawAsync``) runs each blocking call in the event loop's default
executor, which has min(32, CPUs + 4) threads: ten vehicles with three plans each would queue behind
one another there, and so would anything else the daemon runs in that executor. This module uses the
callback (``*_async``) variants of the same ``MissionRaw`` plugin instead, so no thread is held while a
transfer runs. Building that plugin needs the sync ``System`` the asyncio one wraps (``System._system``,
the only private attribute used; re-check on MAVSDK upgrades).
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from mavsdk.asyncio import System
from mavsdk.plugins.mission_raw import MissionItem, MissionPlan, MissionRaw, MissionRawError, MissionRawResult

from gcs.mission_items import MissionType, RawItem
from gcs.uplink.direct import DirectMissionMessages

logger = logging.getLogger(__name__)

GCS_TIMEOUT = "GCS_TIMEOUT"  # our own bound on a transfer ran out before MAVSDK answered
ProgressSink = Callable[[float], None]


@dataclass(frozen=True, slots=True)
class Transfer:
    """How one MAVSDK transfer ended. ``result``: a MissionRawResult name, or ``GCS_TIMEOUT``."""

    result: str
    items: tuple[RawItem, ...] = ()
    last_item_sent: int | None = None

    @property
    def ok(self) -> bool:
        return self.result == MissionRawResult.SUCCESS.name


def to_mavsdk(item: RawItem) -> MissionItem:
    return MissionItem(
        seq=item.seq,
        frame=int(item.frame),
        command=int(item.command),
        current=item.current,
        autocontinue=item.autocontinue,
        param1=float(item.param1),
        param2=float(item.param2),
        param3=float(item.param3),
        param4=float(item.param4),
        x=int(item.x),
        y=int(item.y),
        z=float(item.z),
        mission_type=int(item.mission_type),
    )


def from_mavsdk(item: Any) -> RawItem:
    return RawItem(
        seq=item.seq,
        frame=item.frame,
        command=item.command,
        current=item.current,
        autocontinue=item.autocontinue,
        param1=item.param1,
        param2=item.param2,
        param3=item.param3,
        param4=item.param4,
        x=item.x,
        y=item.y,
        z=item.z,
        mission_type=item.mission_type,
    )


class _Settler:
    """A MAVSDK callback (called on MAVSDK's thread) that settles a future on the event loop."""

    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        self.loop = loop
        self.future: asyncio.Future[tuple[Any, ...]] = loop.create_future()

    def __call__(self, *values: Any) -> None:
        try:
            self.loop.call_soon_threadsafe(self._set, values)
        except RuntimeError:  # the loop is closed: nobody waits for this any more
            pass

    def _set(self, values: tuple[Any, ...]) -> None:
        if not self.future.done():
            self.future.set_result(values)


class MissionClient:
    """Mission, geofence and rally transfers for one vehicle (MAVSDK queues them per vehicle)."""

    def __init__(self, system: System, system_id: int) -> None:
        self.system = system
        self._plugin = MissionRaw(system._system)
        self._direct = DirectMissionMessages(system, system_id)

    async def upload(
        self, mission_type: int, items: Sequence[RawItem], timeout_s: float, progress: ProgressSink | None = None
    ) -> Transfer:
        loop = asyncio.get_running_loop()
        settle = _Settler(loop)
        wire = [to_mavsdk(item) for item in items]
        last_sent: list[int] = []
        if mission_type == MissionType.MISSION:
            on_progress = self._progress_sink(loop, len(items), last_sent, progress)
            self._plugin.upload_mission_with_progress_async(MissionPlan(wire), _FinalOnly(settle, on_progress))
        elif mission_type == MissionType.FENCE:
            self._plugin.upload_geofence_async(wire, settle)
        else:
            self._plugin.upload_rally_points_async(wire, settle)
        values = await self._wait(settle, timeout_s, mission_type, upload=True)
        sent = last_sent[-1] if last_sent else None
        transfer = Transfer(_result_name(values), last_item_sent=sent)
        if not transfer.ok:
            self._direct.cancel(mission_type)
        return transfer

    async def download(self, mission_type: int, timeout_s: float) -> Transfer:
        settle = _Settler(asyncio.get_running_loop())
        if mission_type == MissionType.MISSION:
            self._plugin.download_mission_async(settle)
        elif mission_type == MissionType.FENCE:
            self._plugin.download_geofence_async(settle)
        else:
            self._plugin.download_rallypoints_async(settle)
        values = await self._wait(settle, timeout_s, mission_type, upload=False)
        result = _result_name(values)
        if result != "SUCCESS":
            self._direct.cancel(mission_type)
            return Transfer(result)
        return Transfer(result, tuple(from_mavsdk(i) for i in values[1]))

    async def clear_mission(self, timeout_s: float) -> str:
        """MISSION_CLEAR_ALL on PX4; on ArduPilot MAVSDK uploads a one-item (home only) mission."""
        settle = _Settler(asyncio.get_running_loop())
        self._plugin.clear_mission_async(settle)
        return _result_name(await self._wait(settle, timeout_s, None, upload=False))

    async def clear_plan(self, mission_type: int, timeout_s: float) -> str:
        """MISSION_CLEAR_ALL for one plan type (fence and rally; MAVSDK's mission_raw has no such call)."""
        return await self._direct.clear(mission_type, timeout_s)

    async def start_mission(self, timeout_s: float) -> str:
        """Switch to the mission flight mode (PX4 AUTO.MISSION, ArduPilot AUTO)."""
        settle = _Settler(asyncio.get_running_loop())
        self._plugin.start_mission_async(settle)
        return _result_name(await self._wait(settle, timeout_s, None, upload=False))

    async def is_connected(self) -> bool:
        return bool(await self.system.is_connected())

    async def _wait(
        self, settle: _Settler, timeout_s: float, mission_type: int | None, upload: bool
    ) -> tuple[Any, ...]:
        try:
            return await asyncio.wait_for(settle.future, timeout_s)
        except TimeoutError:
            self._cancel(mission_type, upload)
            return (GCS_TIMEOUT,)

    def _cancel(self, mission_type: int | None, upload: bool) -> None:
        if mission_type != MissionType.MISSION:
            return  # MAVSDK can only cancel mission transfers; the others end on MAVSDK's own timeout
        try:
            if upload:
                self._plugin.cancel_mission_upload()
            else:
                self._plugin.cancel_mission_download()
        except MissionRawError as err:
            logger.debug("cancel after timeout: %s", err)

    @staticmethod
    def _progress_sink(
        loop: asyncio.AbstractEventLoop, n_items: int, last_sent: list[int], progress: ProgressSink | None
    ) -> Callable[[float], None]:
        def on_progress(fraction: float) -> None:  # runs on MAVSDK's thread
            # MAVSDK reports (seq + 1) / (n + 1) as it sends item seq (the +1 is the final ACK)
            seq = round(fraction * (n_items + 1)) - 1
            if seq >= 0:
                last_sent.append(min(n_items - 1, seq))
            if progress is not None:
                try:
                    loop.call_soon_threadsafe(progress, fraction)
                except RuntimeError:
                    pass

        return on_progress


class _FinalOnly:
    """The progress-upload callback: NEXT results feed progress, the final result settles."""

    def __init__(self, settle: _Settler, on_progress: Callable[[float], None]) -> None:
        self.settle, self.on_progress = settle, on_progress

    def __call__(self, result: Any, data: Any, user_data: Any = None) -> None:
        if result == MissionRawResult.NEXT:
            self.on_progress(float(data.progress))
        else:
            self.settle(result)


def _result_name(values: tuple[Any, ...]) -> str:
    result = values[0]
    return result if isinstance(result, str) else MissionRawResult(result).name
