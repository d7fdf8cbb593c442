"""The GCS-side mission protocol over MAVSDK's MavlinkDirect plugin: one vehicle's link, in real time.

``DirectLink`` subscribes (at its first transfer) to the mission messages of its vehicle
(MISSION_REQUEST[_INT], _COUNT, _ITEM_INT, _ACK) and sends through the same plugin, so the one
``Mavsdk`` instance keeps owning the connection (and its heartbeats, discovery and the other plugins).
``run(machine)`` drives a sans-IO machine from ``gcs.uplink.protocol*``: MAVSDK's callback thread hands
each message to the event loop (``_Inbox``: one wake-up of the loop per batch of messages; the JSON is
parsed there, to keep MAVSDK's callbacks short), the machine answers on the loop, and its
deadline is an event-loop timer. Nothing blocks a thread while a transfer runs, so the transfers of
every vehicle proceed concurrently, and MAVSDK's default-executor threads stay free.

Also here: ``clear`` (MISSION_CLEAR_ALL with re-sends, for fence and rally, which mission_raw cannot
clear) and ``cancel`` (MISSION_ACK(OPERATION_CANCELLED), the mission protocol's cancel: PX4 otherwise
stays busy with a dead transfer for its 5 s protocol timeout and refuses the retry with MAV_MISSION_ERROR).
"""

from __future__ import annotations

import asyncio
import json
import logging
import math
import weakref
from collections import deque
from collections.abc import Callable
from typing import Any

from mavsdk.asyncio import System
from mavsdk.plugins.mavlink_direct import MavlinkDirect, MavlinkDirectError, MavlinkMessage

from gcs.uplink.protocol import ClearMachine, Machine
from gcs.uplink.retry import ProtocolTiming, RetryTimer
from gcs.uplink.wire import (
    AUTOPILOT_COMPONENT_ID,
    GCS_COMPONENT_ID,
    GCS_SYSTEM_ID,
    MAV_MISSION_OPERATION_CANCELLED,
    Msg,
    Transfer,
)

logger = logging.getLogger(__name__)

GCS_TIMEOUT = "GCS_TIMEOUT"  # the caller's bound on a transfer ran out before it ended
MISSION_MESSAGES = ("MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ACK")
ProgressSink = Callable[[float], None]
# One encoder for every message: json.dumps with a non-default option builds a new encoder per call.
_JSON = json.JSONEncoder(allow_nan=False, separators=(",", ":"))


class DirectLink:
    """Mission-protocol messages to and from one vehicle through MAVSDK's MavlinkDirect plugin."""

    def __init__(self, system: System, system_id: int, timing: ProtocolTiming | None = None) -> None:
        self.system_id = system_id
        self.timer = RetryTimer(timing if timing is not None else ProtocolTiming())
        self._loop = asyncio.get_running_loop()
        self._inbox = _Inbox.of(self._loop)
        self._plugin = MavlinkDirect(system._system)
        self._handler: Callable[[Msg], None] | None = None
        self._send_errors = 0
        self._subscribed = False  # subscribed on the first transfer, then kept while the link lives

    # --- transfers -------------------------------------------------------------------------------
    async def run(self, machine: Machine, timeout_s: float, progress: ProgressSink | None = None) -> Transfer:
        """Drive ``machine`` until it ends or ``timeout_s`` passes (then ``GCS_TIMEOUT``)."""
        if self._handler is not None:
            raise RuntimeError(f"system {self.system_id}: a transfer is already running on this link")
        if not self._subscribed:
            for name in MISSION_MESSAGES:
                self._plugin.subscribe_message(name, self._on_raw)
            self._subscribed = True
        driver = _Driver(self, machine, progress)
        self._handler = driver.on_message
        try:
            driver.pump(machine.start(self._loop.time()))
            await asyncio.wait_for(driver.done, timeout_s)
        except TimeoutError:
            pass
        finally:
            self._handler = None
            driver.stop()
        if machine.outcome is not None:
            return machine.outcome
        return Transfer(GCS_TIMEOUT, note=f"the transfer exceeded its bound of {timeout_s:.0f} s")

    async def clear(self, mission_type: int, timeout_s: float) -> str:
        """MISSION_CLEAR_ALL(mission_type), re-sent until answered; a MissionRawResult name."""
        outcome = await self.run(ClearMachine(mission_type, self.timer), timeout_s)
        return "TIMEOUT" if outcome.result == GCS_TIMEOUT else outcome.result

    def cancel(self, mission_type: int) -> None:
        """Tell the vehicle to drop any transfer of ``mission_type`` with us (no answer is expected)."""
        self.send(Msg("MISSION_ACK", {"type": MAV_MISSION_OPERATION_CANCELLED, "mission_type": mission_type}))

    # --- the wire --------------------------------------------------------------------------------
    def send(self, msg: Msg) -> None:
        body = {"target_system": self.system_id, "target_component": AUTOPILOT_COMPONENT_ID, **msg.fields}
        try:
            message = MavlinkMessage(
                message_name=msg.name,
                system_id=GCS_SYSTEM_ID,
                component_id=GCS_COMPONENT_ID,
                target_system_id=self.system_id,
                target_component_id=AUTOPILOT_COMPONENT_ID,
                fields_json=_JSON.encode(body),
            )
            self._plugin.send_message(message)
        except (MavlinkDirectError, ValueError) as err:  # taken as a lost datagram: the timers re-send
            self._send_errors += 1
            if self._send_errors == 1 or self._send_errors % 1000 == 0:
                n = self._send_errors
                logger.warning("system %d: could not send %s (%d so far): %s", self.system_id, msg.name, n, err)

    def _on_raw(self, raw: MavlinkMessage, _user_data: Any = None) -> None:
        """MAVSDK's callback thread: keep only what is for us, and hand it to the event loop (kept short:
        MAVSDK drops callbacks when a subscriber does not keep up)."""
        if raw.system_id != self.system_id or self._handler is None:
            return
        if raw.target_system_id in (0, GCS_SYSTEM_ID):
            self._inbox.put(self, raw.message_name, raw.fields_json)

    def dispatch(self, name: str, fields_json: str) -> None:
        """On the event loop: hand the message to the running transfer, if there is one."""
        handler = self._handler
        if handler is None:
            return
        try:
            fields = json.loads(fields_json)
        except ValueError:
            logger.debug("system %d: unreadable %s: %r", self.system_id, name, fields_json)
            return
        handler(Msg(name, fields))


class _Inbox:
    """Messages from MAVSDK's receive thread to the event loop, all links of one loop together, with
    one wake-up of the loop per batch (``call_soon_threadsafe`` per message would wake it per message).

    The flag is cleared before the queue is drained, so a message put meanwhile is either drained now
    or schedules another drain; the GIL orders the deque and flag operations of the two threads.
    """

    _by_loop: weakref.WeakKeyDictionary[asyncio.AbstractEventLoop, _Inbox] = weakref.WeakKeyDictionary()

    def __init__(self, loop: asyncio.AbstractEventLoop) -> None:
        self.loop = loop
        self._queue: deque[tuple[DirectLink, str, str]] = deque()
        self._scheduled = False

    @classmethod
    def of(cls, loop: asyncio.AbstractEventLoop) -> _Inbox:
        inbox = cls._by_loop.get(loop)
        if inbox is None:
            inbox = cls._by_loop[loop] = cls(loop)
        return inbox

    def put(self, link: DirectLink, name: str, fields_json: str) -> None:
        """From any thread."""
        self._queue.append((link, name, fields_json))
        if not self._scheduled:
            self._scheduled = True
            try:
                self.loop.call_soon_threadsafe(self._drain)
            except RuntimeError:  # the loop is closed: nobody is listening any more
                self._queue.clear()

    def _drain(self) -> None:
        self._scheduled = False
        while self._queue:
            link, name, fields_json = self._queue.popleft()
            try:
                link.dispatch(name, fields_json)
            except Exception:  # one broken transfer must not stall the others' messages
                logger.exception("system %d: handling %s failed", link.system_id, name)


class _Driver:
    """One run of a machine on the event loop: messages in, sends out, the deadline as a loop timer."""

    def __init__(self, link: DirectLink, machine: Machine, progress: ProgressSink | None) -> None:
        self.link, self.machine, self.progress = link, machine, progress
        self.loop = asyncio.get_running_loop()
        self.done: asyncio.Future[None] = self.loop.create_future()
        self._timer: asyncio.TimerHandle | None = None
        self._timer_at = math.inf
        self._reported = -1.0

    def on_message(self, msg: Msg) -> None:
        self.pump(self.machine.on_message(msg, self.loop.time()))

    def pump(self, out: list[Msg]) -> None:
        """Send what the machine asked for, report progress, and keep its timer armed."""
        for msg in out:
            self.link.send(msg)
        machine = self.machine
        if self.progress is not None and machine.progress != self._reported:
            self._reported = machine.progress
            self.progress(machine.progress)
        if machine.outcome is not None:
            if not self.done.done():
                self.done.set_result(None)
            return
        if machine.deadline_s < self._timer_at:  # a later deadline is found when the timer fires
            if self._timer is not None:
                self._timer.cancel()
            self._timer_at = machine.deadline_s
            self._timer = self.loop.call_at(machine.deadline_s, self._fire)

    def _fire(self) -> None:
        self._timer, self._timer_at = None, math.inf
        self.pump(self.machine.on_timer(self.loop.time()))

    def stop(self) -> None:
        if self._timer is not None:
            self._timer.cancel()
        if not self.done.done():
            self.done.cancel()
