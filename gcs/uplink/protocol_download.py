"""Download (MISSION_REQUEST_LIST, MISSION_COUNT, one request per item, our final MISSION_ACK) as a
sans-IO machine.

What the vehicles allow (source as in ``protocol_upload``):

- PX4 tracks the download: it serves only the seq it expects next or a repeat of the last one, and ends
  the transfer with ERROR on anything else (``handle_mission_request_both``). So requests go one at a
  time, and a timeout repeats the pending one (PX4 reads it as "again" or as the next, whichever it is).
  It stays busy with the download until it hears our final MISSION_ACK (or for 5 s), refusing uploads
  meanwhile, so that ACK is sent ``final_ack_repeats`` times (a repeat in its idle state is ignored).
- ArduPilot keeps no download state (``MissionItemProtocol::handle_mission_request_int`` answers any seq
  on its own), so up to ``download_window`` requests are kept in flight and the missing ones re-requested
  on timeout. Mission item 0 it returns is its home. It answers DENIED while it is receiving an upload.
- Items arriving twice, or ones never asked for, are dropped. A repeated MISSION_COUNT is ignored (it is
  the answer to a re-sent MISSION_REQUEST_LIST). A NACK ends the download once the vehicle stands by it
  (``protocol``: NACKs in doubt), so that one left over from the upload before (ArduPilot answers a late
  copy of an item with INVALID_SEQUENCE or ERROR) does not.
"""

from __future__ import annotations

from collections import Counter

from gcs.mission.items import RawItem
from gcs.uplink.protocol import Machine
from gcs.uplink.retry import RetryTimer
from gcs.uplink.wire import MAV_MISSION_ACCEPTED, Msg, item_from_fields


class DownloadMachine(Machine):
    def __init__(self, mission_type: int, autopilot: str, timer: RetryTimer) -> None:
        super().__init__(mission_type, timer)
        self.window = max(1, self.timing.download_window) if autopilot == "ardupilot" else 1
        self.count: int | None = None
        self.items: dict[int, RawItem] = {}
        self._next = 0  # every seq below this has been requested
        self._requested_at: dict[int, float] = {}
        self._requests: Counter[int] = Counter()
        self._missing: set[int] = set()  # requested, not yet received
        self._list_sent_at = 0.0
        self._list_sends = 0

    def _begin(self, now_s: float) -> list[Msg]:
        return [self._list_msg(now_s)]

    def _handle(self, msg: Msg, now_s: float) -> list[Msg]:
        if msg.name == "MISSION_COUNT":
            return self._on_count(msg.int("count"), now_s)
        if msg.name == "MISSION_ITEM_INT":
            return self._on_item(msg, now_s)
        if msg.name == "MISSION_ACK":
            self._on_ack(msg.int("type"), now_s)
        return []

    def _resend(self, now_s: float) -> list[Msg]:
        if self.count is None:
            return [self._list_msg(now_s)]
        return [self._request_msg(seq, now_s) for seq in self._outstanding()]

    def _pending_seq(self) -> int | None:
        missing = self._outstanding()
        return missing[0] if missing else None

    # --- answers ---------------------------------------------------------------------------------
    def _on_count(self, count: int, now_s: float) -> list[Msg]:
        self._still_in_transfer()
        if self.count is not None:
            return []
        if self._list_sends == 1:
            self.timer.sample(now_s - self._list_sent_at)
        self.count = count
        self._progressed(now_s)
        if count == 0:
            return self._complete()
        return self._fill(now_s)

    def _on_item(self, msg: Msg, now_s: float) -> list[Msg]:
        seq = msg.int("seq")
        if self.count is None or seq >= self._next or seq in self.items:
            return []  # not asked for, or a duplicate (which may be late: no proof the vehicle is still with us)
        self._still_in_transfer()
        self.items[seq] = item_from_fields(msg.fields)
        self._missing.discard(seq)
        if self._requests[seq] == 1:
            self.timer.sample(now_s - self._requested_at[seq])
        self._progressed(now_s)
        self.progress = len(self.items) / self.count
        if len(self.items) == self.count:
            return self._complete()
        out = self._fill(now_s)
        self._set_deadline()
        return out

    def _on_ack(self, result: int, now_s: float) -> None:
        if result != MAV_MISSION_ACCEPTED:  # ACCEPTED: left over from an upload
            self._nack(result, self._pending_seq(), now_s)

    def _complete(self) -> list[Msg]:
        assert self.count is not None
        self._finish("SUCCESS", tuple(self.items[seq] for seq in range(self.count)))
        ack = Msg("MISSION_ACK", {"type": MAV_MISSION_ACCEPTED, "mission_type": self.mission_type})
        return [ack] * max(1, self.timing.final_ack_repeats)

    # --- requests --------------------------------------------------------------------------------
    def _fill(self, now_s: float) -> list[Msg]:
        """Request new seqs until ``window`` requests are outstanding."""
        assert self.count is not None
        out = []
        while self._next < self.count and len(self._missing) < self.window:
            self._missing.add(self._next)
            out.append(self._request_msg(self._next, now_s))
            self._next += 1
        return out

    def _outstanding(self) -> list[int]:
        return sorted(self._missing)

    def _set_deadline(self) -> None:
        missing = self._outstanding()
        if missing:
            oldest_s = min(self._requested_at[seq] for seq in missing)
            self.deadline_s = oldest_s + self.timer.timeout_s

    def _list_msg(self, now_s: float) -> Msg:
        self._list_sent_at = now_s
        self._list_sends += 1
        self.deadline_s = now_s + self.timer.timeout_s
        return Msg("MISSION_REQUEST_LIST", {"mission_type": self.mission_type})

    def _request_msg(self, seq: int, now_s: float) -> Msg:
        self._requested_at[seq] = now_s
        self._requests[seq] += 1
        self.deadline_s = now_s + self.timer.timeout_s
        return Msg("MISSION_REQUEST_INT", {"seq": seq, "mission_type": self.mission_type})
