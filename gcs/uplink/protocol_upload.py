"""Upload (MISSION_COUNT, then the items the vehicle requests, then its MISSION_ACK) as a sans-IO machine.

How the vehicles behave, read in their source (``MavlinkMissionManager::handle_mission_item_both`` /
``handle_mission_count`` in PX4's ``src/modules/mavlink/mavlink_mission.cpp``; ``MissionItemProtocol::
handle_mission_item`` / ``handle_mission_count`` and ``GCS_MAVLINK::handle_mission_item`` in ArduPilot's
``libraries/GCS_MAVLink/``), and what the machine does about it:

- Both ask for one seq at a time and ask again on their own timer (PX4 250 ms, ArduPilot 1 s). The GCS
  does not wait for that: when a request goes unanswered for ``RetryTimer.timeout_s`` it re-sends the
  item last asked for *and the next one*. The item was lost: the vehicle takes it and then the next.
  The vehicle's next request was lost: it ignores the repeat (PX4) or answers INVALID_SEQUENCE
  (ArduPilot) and takes the next. One timeout mends either loss.
- Every request is answered with the item asked for, even one a re-send may already have answered (a
  spare copy costs one datagram; waiting to see whether it was needed costs a timeout). A request for a
  lower seq is answered too: ArduPilot restarts from 0 when the same GCS's MISSION_COUNT arrives twice.
- MISSION_ACK(ACCEPTED) ends the upload only once the last item has been sent (an ACK left over from an
  earlier transfer of the same type must not pass for this one). A lost final ACK: the timer
  re-sends the last item; PX4 answers ACCEPTED again, ArduPilot (no longer receiving) answers ERROR,
  which is ``UNCONFIRMED``: the caller verifies by download (unless an earlier NACK is in doubt: then the
  ERROR only confirms that NACK).
- ArduPilot's INVALID_SEQUENCE keeps its transfer open (it checks the seq before anything else), so it is
  only noted; if the vehicle then ends the transfer (ERROR), the INVALID_SEQUENCE is the reason. Any other
  NACK ends the upload once the vehicle stands by it (``protocol``: NACKs in doubt), with the item the
  vehicle was asking for.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence

from gcs.mission.items import RawItem
from gcs.uplink.protocol import Machine
from gcs.uplink.retry import RetryTimer
from gcs.uplink.wire import (
    MAV_MISSION_ACCEPTED,
    MAV_MISSION_ERROR,
    MAV_MISSION_INVALID_SEQUENCE,
    Msg,
    item_fields,
)

REQUESTS = frozenset({"MISSION_REQUEST_INT", "MISSION_REQUEST"})  # ArduPilot still sends the float one


class UploadMachine(Machine):
    def __init__(self, items: Sequence[RawItem], mission_type: int, autopilot: str, timer: RetryTimer) -> None:
        super().__init__(mission_type, timer)
        self.items = list(items)
        self.count = len(self.items)
        self.lenient_sequence = autopilot == "ardupilot"  # INVALID_SEQUENCE does not end its transfer
        self.wanted: int | None = None  # the seq of the latest request
        self.highest = -1  # the highest seq requested
        self._sent_at: dict[int, float] = {}
        self._sends: Counter[int] = Counter()
        self._count_sent_at = 0.0
        self._count_sends = 0

    def _begin(self, now_s: float) -> list[Msg]:
        return [self._count_msg(now_s)]

    def _handle(self, msg: Msg, now_s: float) -> list[Msg]:
        if msg.name in REQUESTS:
            return self._on_request(msg.int("seq"), now_s)
        if msg.name == "MISSION_ACK":
            self._on_ack(msg.int("type"), now_s)
        return []

    def _resend(self, now_s: float) -> list[Msg]:
        if self.wanted is None:
            return [self._count_msg(now_s)]
        out = [self._item_msg(self.wanted, now_s)]
        if self.wanted + 1 < self.count:
            out.append(self._item_msg(self.wanted + 1, now_s))
        return out

    def _pending_seq(self) -> int | None:
        return self.wanted

    # --- requests --------------------------------------------------------------------------------
    def _on_request(self, seq: int, now_s: float) -> list[Msg]:
        if not 0 <= seq < self.count:
            return []
        if self.wanted is None or seq >= self.wanted:  # (an older request may be a late copy)
            self._still_in_transfer()
        if seq > self.highest or (self.wanted is not None and seq == self.wanted + 1):
            self._measure(seq, now_s)
            self.highest = max(self.highest, seq)
            self._progressed(now_s)
            self.progress = self.highest / self.count
        self.wanted = seq
        return [self._item_msg(seq, now_s)]

    def _measure(self, seq: int, now_s: float) -> None:
        """A round-trip sample from the exchange that led to this request, if it was sent only once."""
        if seq == 0:
            if self._count_sends == 1:
                self.timer.sample(now_s - self._count_sent_at)
        elif self._sends[seq - 1] == 1:
            self.timer.sample(now_s - self._sent_at[seq - 1])

    # --- the vehicle's MISSION_ACK -----------------------------------------------------------------
    def _on_ack(self, result: int, now_s: float) -> None:
        # (the last item may have gone out as the spare copy of a re-send, before its request was heard)
        last_sent = (self.count - 1) in self._sent_at
        if result == MAV_MISSION_ACCEPTED:
            if self.count == 0 or last_sent:
                self._finish("SUCCESS")
            return  # left over from an earlier transfer: not ours to take
        if self.lenient_sequence and result == MAV_MISSION_INVALID_SEQUENCE:
            self._nack(result, self.wanted, now_s, doubted=False)  # ArduPilot stays in the transfer
            return
        if self.lenient_sequence and result == MAV_MISSION_ERROR and last_sent and not self._in_doubt():
            note = "the last item went out, but no ACCEPTED came; ArduPilot answered the repeat with ERROR"
            self._finish("UNCONFIRMED", seq=self.count - 1, note=f"{note} (no upload in progress)")
            return
        self._nack(result, self.wanted, now_s)

    # --- messages --------------------------------------------------------------------------------
    def _count_msg(self, now_s: float) -> Msg:
        self._count_sent_at = now_s
        self._count_sends += 1
        self.deadline_s = now_s + self.timer.timeout_s
        return Msg("MISSION_COUNT", {"count": self.count, "mission_type": self.mission_type})

    def _item_msg(self, seq: int, now_s: float) -> Msg:
        self._sent_at[seq] = now_s
        self._sends[seq] += 1
        self.deadline_s = now_s + self.timer.timeout_s
        return Msg("MISSION_ITEM_INT", item_fields(self.items[seq]))
