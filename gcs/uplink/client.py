"""One vehicle's mission transfers, as awaitables: our own mission-protocol client, or MAVSDK's mission_raw.

Which one carries uploads and downloads is ``[uplink] transfer``:

- ``"direct"`` (the default, for PX4 and ArduPilot alike): the machines of ``gcs.uplink.protocol*``
  over MAVSDK's MavlinkDirect plugin (``gcs.uplink.direct``), with re-send timing fitted to the link.
  MAVSDK 4.1's transfer client re-sends after a fixed 0.5 s and gives up after 5 sends (not settable
  from Python); ArduPilot re-requests only after 1 s, so two losses in a row on one item end a MAVSDK
  upload, and a 500-item mission at 10 % loss never gets through. Falling back to our client only
  after mission_raw has timed out would restart from item 0 each time and still leave downloads at
  MAVSDK's pace, so the direct client is used from the start.
- ``"mavsdk"``: MAVSDK's mission_raw plugin, as before (kept to compare against, and as an escape hatch).

Clearing the mission and starting it always go through mission_raw (MAVSDK clears an ArduPilot mission
by uploading the one home item, which ArduPilot accepts even in AUTO); fence and rally are cleared with
our MISSION_CLEAR_ALL. MAVSDK's asyncio wrapper (``MissionRawAsync``) runs each blocking call in the
event loop's default executor, which has min(32, CPUs + 4) threads; this module uses the callback
(``*_async``) variants instead, and the direct client holds no thread at all, so every vehicle's
transfer runs at once. Building the plugins needs the sync ``System`` the asyncio one wraps
(``System._system``, the only private attribute used; re-check on MAVSDK upgrades).
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable, Sequence
from typing import Any

from mavsdk.asyncio import System
from mavsdk.plugins.action import Action, ActionResult
from mavsdk.plugins.mission_raw import MissionItem, MissionPlan, MissionRaw, MissionRawError, MissionRawResult

from gcs.config.uplink import UploadOptions
from gcs.mission.items import MissionType, RawItem
from gcs.uplink.direct import GCS_TIMEOUT, DirectLink, ProgressSink
from gcs.uplink.protocol import Machine
from gcs.uplink.protocol_download import DownloadMachine
from gcs.uplink.protocol_upload import UploadMachine
from gcs.uplink.retry import protocol_timing
from gcs.uplink.wire import Transfer

logger = logging.getLogger(__name__)

__all__ = ["GCS_TIMEOUT", "MissionClient", "ProgressSink", "Transfer", "from_mavsdk", "to_mavsdk"]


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
    """Mission, geofence and rally transfers for one vehicle (one at a time: ``Fleet`` serialises them)."""

    def __init__(self, system: System, system_id: int, autopilot: str, options: UploadOptions) -> None:
        self.system = system
        self.autopilot = autopilot
        self.direct = options.transfer == "direct"
        self._plugin = MissionRaw(system._system)
        self._action = Action(system._system)
        self._link = DirectLink(system, system_id, protocol_timing(options))

    async def upload(
        self, mission_type: int, items: Sequence[RawItem], timeout_s: float, progress: ProgressSink | None = None
    ) -> Transfer:
        if self.direct:
            machine = UploadMachine(items, mission_type, self.autopilot, self._link.timer)
            return await self._run(machine, timeout_s, progress)
        return await self._mavsdk_upload(mission_type, items, timeout_s, progress)

    async def download(self, mission_type: int, timeout_s: float) -> Transfer:
        if self.direct:
            return await self._run(DownloadMachine(mission_type, self.autopilot, self._link.timer), timeout_s)
        return await self._mavsdk_download(mission_type, timeout_s)

    async def _run(self, machine: Machine, timeout_s: float, progress: ProgressSink | None = None) -> Transfer:
        transfer = Transfer(GCS_TIMEOUT)
        started_s = asyncio.get_running_loop().time()
        try:
            transfer = await self._link.run(machine, timeout_s, progress)
            return transfer
        finally:  # also when the caller's own bound cancels us: free the vehicle from the dead transfer
            if not transfer.ok and transfer.result != "UNCONFIRMED":
                self._link.cancel(machine.mission_type)
            logger.debug(
                "system %d: %s of type %d: %s in %.2f s, %d message(s) re-sent, timeout now %.3f s",
                self._link.system_id,
                type(machine).__name__,
                machine.mission_type,
                transfer.result,
                asyncio.get_running_loop().time() - started_s,
                machine.resent,
                self._link.timer.timeout_s,
            )

    async def _mavsdk_upload(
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
            self._link.cancel(mission_type)
        return transfer

    async def _mavsdk_download(self, mission_type: int, timeout_s: float) -> Transfer:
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
            self._link.cancel(mission_type)
            return Transfer(result)
        return Transfer(result, tuple(from_mavsdk(i) for i in values[1]))

    async def clear_mission(self, timeout_s: float) -> str:
        """MISSION_CLEAR_ALL on PX4; on ArduPilot MAVSDK uploads a one-item (home only) mission."""
        settle = _Settler(asyncio.get_running_loop())
        self._plugin.clear_mission_async(settle)
        return _result_name(await self._wait(settle, timeout_s, None, upload=False))

    async def clear_plan(self, mission_type: int, timeout_s: float) -> str:
        """MISSION_CLEAR_ALL for one plan type (fence and rally; MAVSDK's mission_raw has no such call)."""
        return await self._link.clear(mission_type, timeout_s)

    async def arm(self, timeout_s: float) -> str:
        """Arm the vehicle (MAV_CMD_COMPONENT_ARM_DISARM), as a ground station's "start mission" does first:
        ``SUCCESS``, else ``ARM_`` and MAVSDK's ActionResult name (``ARM_COMMAND_DENIED``, ...)."""
        settle = _Settler(asyncio.get_running_loop())
        self._action.arm_async(settle)
        values = await self._wait(settle, timeout_s, None, upload=False)
        result = values[0]
        name = result if isinstance(result, str) else ActionResult(result).name
        return "SUCCESS" if name == "SUCCESS" else "ARM_" + name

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
