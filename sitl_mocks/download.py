"""The vehicle side of a download: MISSION_REQUEST_LIST in, MISSION_COUNT and the items out.

PX4 tracks the transfer (only the expected seq or a repeat of the previous one is served; anything
else ends it with ERROR) and goes idle on the GCS's final ACK or after 5 s of silence. ArduPilot
serves any request statelessly, and refuses while it is receiving an upload.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from sitl_mocks.dialect import mavlink as m
from sitl_mocks.flavour import Flavour
from sitl_mocks.items import item_message
from sitl_mocks.outbox import Address, Outbox, ack
from sitl_mocks.store import PlanStore


@dataclass(slots=True)
class _Download:
    partner: Address
    mission_type: int
    count: int
    next_seq: int = 0
    last_recv_s: float = 0.0


class DownloadSender:
    def __init__(self, flavour: Flavour, store: PlanStore, out: Outbox) -> None:
        self.flavour, self.store, self.out = flavour, store, out
        self.active: _Download | None = None

    @property
    def busy(self) -> bool:
        return self.active is not None

    def on_request_list(self, partner: Address, mission_type: int, now_s: float, receiving: bool) -> None:
        if receiving:
            if self.flavour.stateful_download:
                self.out.statustext(m.MAV_SEVERITY_INFO, "Mission download request ignored, already active")
            else:
                ack(self.out, partner, m.MAV_MISSION_DENIED, mission_type)
            return
        active = self.active
        if active is not None and active.next_seq == active.count:
            self.active = active = None  # all sent, final ACK lost: a new request may proceed
        if active is not None and (active.partner != partner or active.mission_type != mission_type):
            self.out.statustext(m.MAV_SEVERITY_INFO, "Mission download request ignored, already active")
            return
        count = self.store.count(mission_type)
        if self.flavour.stateful_download:
            self.active = _Download(partner, mission_type, count, last_recv_s=now_s)
        self.out.send(m.MAVLink_mission_count_message(partner[0], partner[1], count, mission_type))

    def on_request(
        self, partner: Address, seq: int, mission_type: int, as_int: bool, now_s: float, receiving: bool
    ) -> None:
        if self.flavour.stateful_download:
            self._px4_request(partner, seq, mission_type, as_int, now_s)
        elif receiving:
            ack(self.out, partner, m.MAV_MISSION_DENIED, mission_type)
        elif seq < self.store.count(mission_type):
            self._send_item(partner, seq, mission_type, as_int)
        elif mission_type == m.MAV_MISSION_TYPE_MISSION:
            # ArduPilot (MissionItemProtocol_Waypoints::get_item): "educate the GCS" with the real count,
            # then MAV_MISSION_ERROR
            count = self.store.count(mission_type)
            self.out.send(m.MAVLink_mission_count_message(partner[0], partner[1], count, mission_type))
            ack(self.out, partner, m.MAV_MISSION_ERROR, mission_type)
        else:  # MissionItemProtocol_Fence / _Rally::get_item
            ack(self.out, partner, m.MAV_MISSION_INVALID_SEQUENCE, mission_type)

    def _px4_request(self, partner: Address, seq: int, mission_type: int, as_int: bool, now_s: float) -> None:
        active = self.active
        if active is None or active.partner != partner or active.mission_type != mission_type:
            return  # PX4 silently ignores requests outside a transfer
        active.last_recv_s = now_s
        if seq == active.next_seq and seq < active.count:
            active.next_seq += 1
        elif seq != active.next_seq - 1:
            self.active = None
            ack(self.out, partner, m.MAV_MISSION_ERROR, mission_type)
            self.out.statustext(m.MAV_SEVERITY_CRITICAL, "WPM: REJ. CMD: Req. WP was unexpected")
            return
        self._send_item(partner, seq, mission_type, as_int)

    def _send_item(self, partner: Address, seq: int, mission_type: int, as_int: bool) -> None:
        item = self.store.items(mission_type)[seq]
        is_current = mission_type == m.MAV_MISSION_TYPE_MISSION and seq == self.store.current_seq
        item = replace(item, current=int(is_current), mission_type=mission_type)
        self.out.send(item_message(item, partner, as_int))

    def on_ack(self, partner: Address, mission_type: int) -> None:
        """The downloader's final MISSION_ACK (or a cancel) ends the transfer."""
        active = self.active
        if active is not None and active.partner == partner and active.mission_type == mission_type:
            self.active = None
            self.out.event(f"download of {active.count} items (type {mission_type}) acknowledged")

    def tick(self, now_s: float) -> None:
        active = self.active
        if active is not None and now_s - active.last_recv_s > self.flavour.download_timeout_s:
            self.active = None
            self.out.statustext(m.MAV_SEVERITY_CRITICAL, "Operation timeout")
