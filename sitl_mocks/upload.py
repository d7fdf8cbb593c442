"""The vehicle side of an upload: MISSION_COUNT in, item requests out, MISSION_ACK at the end.

Stop-and-wait: the vehicle asks for item 0, then each next seq, re-requesting after the flavour's
interval and giving up after its protocol timeout. PX4 stages the plan and swaps it in on success;
ArduPilot writes each item as it arrives.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

from sitl_mocks.dialect import mavlink as m
from sitl_mocks.flavour import Flavour
from sitl_mocks.items import Item
from sitl_mocks.outbox import Address, Outbox, ack, result_name
from sitl_mocks.spec import NO_FAULT, FaultSpec
from sitl_mocks.store import PlanStore

logger = logging.getLogger(__name__)


@dataclass(slots=True)
class _Upload:
    partner: Address
    mission_type: int
    count: int
    next_seq: int = 0
    staged: list[Item] = field(default_factory=list)
    last_sent_s: float = 0.0
    last_progress_s: float = 0.0


@dataclass(frozen=True, slots=True)
class _Completed:
    partner: Address
    mission_type: int
    count: int


class UploadReceiver:
    """Receives one plan at a time from one partner."""

    def __init__(self, flavour: Flavour, store: PlanStore, faults: FaultSpec, out: Outbox) -> None:
        self.flavour, self.store, self.faults, self.out = flavour, store, faults, out
        self.active: _Upload | None = None
        self.completed: _Completed | None = None
        self.items_received = 0  # every item accepted into a transfer, over the vehicle's life
        self.acks_to_drop = faults.drop_final_acks

    @property
    def busy(self) -> bool:
        return self.active is not None

    def on_count(self, partner: Address, mission_type: int, count: int, now_s: float, other_busy: bool) -> None:
        if self._count_refused(partner, mission_type, now_s, other_busy):
            return
        if count > self.store.capacity[mission_type]:
            ack(self.out, partner, m.MAV_MISSION_NO_SPACE, mission_type)
            if not self.flavour.atomic_mission:
                self.out.statustext(
                    m.MAV_SEVERITY_WARNING, f"Only {self.store.capacity[mission_type]} items are supported"
                )
            return
        if count == 0:
            self.store.clear(mission_type)
            ack(self.out, partner, m.MAV_MISSION_ACCEPTED, mission_type)
            self.out.event(f"cleared mission type {mission_type} (count 0)")
            return
        self.active = _Upload(partner, mission_type, count, last_progress_s=now_s)
        if not self._atomic(mission_type):
            self.store.truncate(mission_type, count)
        self.out.event(f"upload of {count} items (type {mission_type}) from {partner[0]}/{partner[1]}")
        self._request(now_s)

    def _count_refused(self, partner: Address, mission_type: int, now_s: float, other_busy: bool) -> bool:
        """Handle the MISSION_COUNTs that do not start a transfer; True when handled."""
        if self.faults.nack_count_result != NO_FAULT and mission_type == self.faults.nack_mission_type:
            ack(self.out, partner, self.faults.nack_count_result, mission_type)
            return True
        active = self.active
        if active is not None and partner != active.partner:
            result = m.MAV_MISSION_DENIED if self.faults.deny_second_uploader else self.flavour.busy_result
            ack(self.out, partner, result, mission_type)
            return True
        if active is not None and self.flavour.atomic_mission:  # PX4: same partner
            if active.next_seq == 0:  # "looks like our MISSION_REQUEST was lost, try again"
                active.last_progress_s = now_s
                self._request(now_s)
            else:
                self.out.statustext(m.MAV_SEVERITY_CRITICAL, "WPM: REJ. CMD: Busy")
                ack(self.out, partner, m.MAV_MISSION_ERROR, mission_type)
            return True
        if other_busy:
            self.out.statustext(m.MAV_SEVERITY_CRITICAL, "WPM: IGN MISSION_COUNT: Busy")
            ack(self.out, partner, m.MAV_MISSION_ERROR, mission_type)
            return True
        return False  # ArduPilot lets the same partner restart

    def on_item(self, partner: Address, item: Item, now_s: float) -> None:
        active = self.active
        if active is None:
            self._stray_item(partner, item)
            return
        if partner != active.partner:
            self._foreign_item(partner, item, active)
            return
        if item.mission_type != active.mission_type:
            ack(self.out, partner, m.MAV_MISSION_ERROR, item.mission_type)
            return
        if item.seq != active.next_seq:
            self._out_of_order(active, now_s)
            return
        result = self._item_result(active, item)
        if result != m.MAV_MISSION_ACCEPTED:
            self._abort(active, result, item.seq)
            return
        self._accept(active, item, now_s)

    def _item_result(self, active: _Upload, item: Item) -> int:
        f = self.faults
        if f.nack_item_seq == item.seq and active.mission_type == f.nack_mission_type:
            return f.nack_item_result
        return self.flavour.check(item, active.mission_type)

    def _accept(self, active: _Upload, item: Item, now_s: float) -> None:
        stored = self.flavour.normalise(item)
        if self._atomic(active.mission_type):
            active.staged.append(stored)
        else:
            self.store.put(active.mission_type, stored)
        self.items_received += 1
        active.next_seq += 1
        active.last_progress_s = now_s
        if active.next_seq == active.count:
            self._complete(active)
        else:
            self._request(now_s)

    def _complete(self, active: _Upload) -> None:
        if self._atomic(active.mission_type):
            self.store.replace_all(active.mission_type, active.staged)
        self.active = None
        self.completed = _Completed(active.partner, active.mission_type, active.count)
        if active.mission_type == m.MAV_MISSION_TYPE_MISSION and not self.flavour.atomic_mission:
            self.out.statustext(m.MAV_SEVERITY_INFO, "Flight plan received")
        self.out.event(f"upload complete: {active.count} items (type {active.mission_type})")
        if self.acks_to_drop > 0:
            self.acks_to_drop -= 1
            self.out.event("final MISSION_ACK dropped (fault)")
            return
        ack(self.out, active.partner, m.MAV_MISSION_ACCEPTED, active.mission_type)

    def _abort(self, active: _Upload, result: int, seq: int) -> None:
        self.active = None
        ack(self.out, active.partner, result, active.mission_type)
        self.out.event(f"upload rejected at item {seq}: {result_name(result)}")

    def _out_of_order(self, active: _Upload, now_s: float) -> None:
        if self.flavour.atomic_mission:
            active.last_progress_s = now_s  # PX4 ignores the item; its re-request timer asks again
        else:
            ack(self.out, active.partner, m.MAV_MISSION_INVALID_SEQUENCE, active.mission_type)

    def _stray_item(self, partner: Address, item: Item) -> None:
        done = self.completed
        if not self.flavour.atomic_mission:
            # ArduPilot (GCS_MAVLINK::handle_mission_item): not receiving -> MAV_MISSION_ERROR, even for a
            # repeat of the last item of a completed upload whose final ACK the GCS missed
            ack(self.out, partner, m.MAV_MISSION_ERROR, item.mission_type)
            return
        if done is not None and partner == done.partner and item.seq + 1 == done.count:
            # PX4: the GCS missed our final ACK and repeats the last item
            ack(self.out, partner, m.MAV_MISSION_ACCEPTED, done.mission_type)
        else:
            self.out.statustext(m.MAV_SEVERITY_CRITICAL, "IGN MISSION_ITEM: No transfer")
            ack(self.out, partner, m.MAV_MISSION_ERROR, item.mission_type)

    def _foreign_item(self, partner: Address, item: Item, active: _Upload) -> None:
        if self.flavour.atomic_mission and not self.faults.deny_second_uploader:
            self.out.statustext(m.MAV_SEVERITY_CRITICAL, "REJ. MIS ITEM: partner id mismatch")
            return
        result = m.MAV_MISSION_INVALID_SEQUENCE if item.seq != active.next_seq else m.MAV_MISSION_DENIED
        ack(self.out, partner, result, item.mission_type)

    def forget_completed(self) -> None:
        """PX4 keeps one transfer seq for uploads and downloads: after a download has started, a repeated
        last item of the upload before is no longer recognised (``_transfer_seq`` has moved on)."""
        self.completed = None

    def on_cancel(self, partner: Address) -> None:
        """MISSION_ACK(OPERATION_CANCELLED) from the uploader (PX4 honours it; ArduPilot times out)."""
        if self.active is not None and partner == self.active.partner and self.flavour.atomic_mission:
            self.out.event("upload cancelled by the GCS")
            self.active = None

    def tick(self, now_s: float) -> None:
        active = self.active
        if active is None:
            return
        if now_s - active.last_progress_s > self.flavour.upload_timeout_s:
            self.active = None
            if self.flavour.atomic_mission:
                self.out.statustext(m.MAV_SEVERITY_CRITICAL, "Operation timeout")
            else:
                ack(self.out, active.partner, m.MAV_MISSION_OPERATION_CANCELLED, active.mission_type)
                self.out.statustext(m.MAV_SEVERITY_WARNING, "Mission upload timeout")
            self.out.event(f"upload timed out waiting for item {active.next_seq}")
        elif now_s - active.last_sent_s > self.flavour.rerequest_s:
            self._request(now_s)

    def _request(self, now_s: float) -> None:
        active = self.active
        assert active is not None
        target = active.partner
        if self.flavour.request_int:
            msg = m.MAVLink_mission_request_int_message(target[0], target[1], active.next_seq, active.mission_type)
        else:
            msg = m.MAVLink_mission_request_message(target[0], target[1], active.next_seq, active.mission_type)
        self.out.send(msg)
        active.last_sent_s = now_s

    def _atomic(self, mission_type: int) -> bool:
        return self.flavour.atomic_mission or mission_type != m.MAV_MISSION_TYPE_MISSION
