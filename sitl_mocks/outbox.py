"""What the protocol parts of a vehicle need from it: a way to send, to say things, and to report."""

from __future__ import annotations

from typing import Protocol

from sitl_mocks.dialect import MAVLinkMessage, mavlink

Address = tuple[int, int]  # (system id, component id) of a MAVLink partner


class Outbox(Protocol):
    def send(self, msg: MAVLinkMessage) -> None: ...

    def statustext(self, severity: int, text: str) -> None: ...

    def event(self, text: str) -> None: ...


def ack(out: Outbox, partner: Address, result: int, mission_type: int) -> None:
    out.send(mavlink.MAVLink_mission_ack_message(partner[0], partner[1], result, mission_type))


def result_name(result: int) -> str:
    entry = mavlink.enums["MAV_MISSION_RESULT"].get(result)
    return entry.name if entry is not None else str(result)
