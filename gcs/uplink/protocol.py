"""The GCS side of the MAVLink mission protocol as sans-IO state machines (no sockets, no clock, no MAVSDK).

A machine is driven from outside: ``start(now_s)``, then ``on_message(msg, now_s)`` for every mission
message from its vehicle and ``on_timer(now_s)`` once ``deadline_s`` has passed; each call returns the
messages to send. ``outcome`` is set (a ``Transfer``) when it is over. ``gcs.uplink.direct`` drives the
machines over MAVSDK's MavlinkDirect plugin in real time; the protocol tests drive them against the mock
autopilots with a simulated clock.

The rules common to all machines: only messages of the machine's ``mission_type`` are looked at; a
timeout re-sends what is pending (``_resend``) after ``RetryTimer.timeout_s``; no progress for
``link_silence_timeout_s`` ends the transfer with ``TIMEOUT``.

A NACK (MISSION_ACK other than ACCEPTED) is taken at its word only when the vehicle stands by it: a
NACK may be left over from the transfer before (a late copy of an item answered after that transfer
ended), or be one PX4 sends without ending the transfer (ERROR to a late repeat of MISSION_COUNT). So a
NACK puts the machine in doubt, and at the next timeout what is pending goes out once more; the next
sign that the vehicle is still in the transfer (a request, an item, an ACCEPTED) clears the doubt; a NACK
after that re-send, or silence until the following timeout, ends the transfer with the first NACK as the
reason (the vehicle has gone idle: PX4 ignores requests then and answers items with ERROR; ArduPilot
answers both with a NACK). A genuine NACK so costs about one timeout more than believing it at once.

The machines: ``UploadMachine`` (``protocol_upload``), ``DownloadMachine`` (``protocol_download``) and
``ClearMachine`` below.
"""

from __future__ import annotations

import math

from gcs.uplink.retry import RetryTimer
from gcs.uplink.wire import Msg, Transfer, result_name

CLOCK_SLACK_S = 1e-4  # an event-loop timer may fire this much before its deadline


class Machine:
    """What every transfer machine shares: outcome, deadline, silence detection and progress."""

    def __init__(self, mission_type: int, timer: RetryTimer) -> None:
        self.mission_type = mission_type
        self.timer = timer
        self.timing = timer.timing
        self.outcome: Transfer | None = None
        self.deadline_s = math.inf
        self.last_progress_s = 0.0
        self.progress = 0.0  # fraction done, 0..1
        self.resent = 0  # messages sent again after a timeout
        self._nacks: list[tuple[int, int | None, bool]] = []  # (result, seq, doubted) since the vehicle last spoke
        self._resent_in_doubt = False

    def start(self, now_s: float) -> list[Msg]:
        self.last_progress_s = now_s
        self.timer.progressed()
        return self._begin(now_s)

    def on_message(self, msg: Msg, now_s: float) -> list[Msg]:
        if self.outcome is not None or msg.int("mission_type") != self.mission_type:
            return []
        return self._handle(msg, now_s)

    def on_timer(self, now_s: float) -> list[Msg]:
        if self.outcome is not None or now_s + CLOCK_SLACK_S < self.deadline_s:
            return []
        if self._in_doubt():
            if self._resent_in_doubt:
                self._believe_nacks()
                return []
            self._resent_in_doubt = True
        silent_s = now_s - self.last_progress_s
        if silent_s >= self.timing.link_silence_timeout_s:
            note = f"no progress for {silent_s:.1f} s (link_silence_timeout_s)"
            self._finish("TIMEOUT", seq=self._pending_seq(), note=note)
            return []
        self.timer.expired()
        out = self._resend(now_s)
        self.resent += len(out)
        self.deadline_s = now_s + self.timer.timeout_s
        return out

    def _progressed(self, now_s: float) -> None:
        self.last_progress_s = now_s
        self.timer.progressed()

    def _finish(self, result: str, items: tuple = (), seq: int | None = None, note: str = "") -> None:
        if self.outcome is None:
            self.outcome = Transfer(result, items, seq, note)
            if result == "SUCCESS":
                self.progress = 1.0

    def _pending_seq(self) -> int | None:
        """The item a failure concerns, when there is one."""
        return None

    # --- NACKs -----------------------------------------------------------------------------------
    def _nack(self, result: int, seq: int | None, now_s: float, doubted: bool = True) -> None:
        """A NACK for ``seq``; ``doubted=False`` only notes it (it does not end a transfer by itself)."""
        self._nacks.append((result, seq, doubted))
        if not doubted:
            return
        if self._resent_in_doubt:  # it says so again after what was pending went out once more
            self._believe_nacks()
        else:
            self.deadline_s = min(self.deadline_s, now_s + self.timer.timeout_s)

    def _still_in_transfer(self) -> None:
        """The vehicle asked for or sent something of this transfer: earlier NACKs were not the end."""
        if self._nacks:
            self._nacks.clear()
            self._resent_in_doubt = False

    def _in_doubt(self) -> bool:
        return any(d for _, _, d in self._nacks)

    def _believe_nacks(self) -> None:
        result, seq, _ = self._nacks[0]
        names = ", then ".join(result_name(r) for r, _, _ in self._nacks)
        note = f"the vehicle answered {names} and stopped asking" if len(self._nacks) > 1 else ""
        self._finish(result_name(result), seq=seq, note=note)

    # --- what each machine defines ------------------------------------------------------------
    def _begin(self, now_s: float) -> list[Msg]:
        raise NotImplementedError

    def _handle(self, msg: Msg, now_s: float) -> list[Msg]:
        raise NotImplementedError

    def _resend(self, now_s: float) -> list[Msg]:
        raise NotImplementedError


class ClearMachine(Machine):
    """MISSION_CLEAR_ALL(mission_type), re-sent until the vehicle's MISSION_ACK (PX4 ignores a clear while
    it is busy with a transfer; both autopilots clear again harmlessly when a repeat arrives)."""

    def _begin(self, now_s: float) -> list[Msg]:
        return self._resend(now_s)

    def _handle(self, msg: Msg, now_s: float) -> list[Msg]:
        if msg.name == "MISSION_ACK":  # a clear has no transfer to stay in: its answer is final
            self._finish(result_name(msg.int("type")))
        return []

    def _resend(self, now_s: float) -> list[Msg]:
        self.deadline_s = now_s + self.timer.timeout_s
        return [Msg("MISSION_CLEAR_ALL", {"mission_type": self.mission_type})]
