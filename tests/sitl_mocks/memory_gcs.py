"""A tiny stop-and-wait GCS over ``MemoryLink`` for protocol tests (simulated clock, no sockets)."""

from __future__ import annotations

import math
from collections.abc import Sequence

from sitl_mocks.dialect import MAVLinkMessage
from sitl_mocks.dialect import mavlink as m
from sitl_mocks.memory import MemoryLink

LAT0_E7 = 473977419
LON0_E7 = 85455938
NAN = math.nan


def item(
    seq: int,
    command: int = m.MAV_CMD_NAV_WAYPOINT,
    frame: int = m.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    params: tuple[float, float, float, float] = (0.0, 2.0, 0.0, NAN),
    z: float = 30.0,
    mission_type: int = 0,
    target: int = 1,
    x: int | None = None,
) -> MAVLinkMessage:
    """A MISSION_ITEM_INT as MAVSDK sends it; waypoints 10 m apart northwards by default."""
    lat = LAT0_E7 + seq * 900 if x is None else x
    return m.MAVLink_mission_item_int_message(
        target, 1, seq, frame, command, int(seq == 0 and mission_type == 0), 1, *params, lat, LON0_E7, z, mission_type
    )


def waypoints(n: int, target: int = 1, z: float = 30.0) -> list[MAVLinkMessage]:
    return [item(i, target=target, z=z + 0.337 * i) for i in range(n)]


def upload(
    link: MemoryLink, items: Sequence[MAVLinkMessage], target: int = 1, mission_type: int = 0, timeout_s: float = 20.0
) -> int | None:
    """Upload ``items`` like a GCS (answering every request); the MISSION_ACK type, or None on timeout."""
    link.send(m.MAVLink_mission_count_message(target, 1, len(items), mission_type))
    return serve_requests(link, items, target, mission_type, timeout_s)


def serve_requests(
    link: MemoryLink, items: Sequence[MAVLinkMessage], target: int, mission_type: int, timeout_s: float
) -> int | None:
    end_s = link.now_s + timeout_s
    while link.now_s < end_s:
        for msg in link.run(link.step_s):
            if msg.get_srcSystem() != target:
                continue
            kind = msg.get_type()
            if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST") and msg.mission_type == mission_type:
                link.send(items[msg.seq])
            elif kind == "MISSION_ACK":
                return int(msg.type)
    return None


def download(link: MemoryLink, target: int = 1, mission_type: int = 0, timeout_s: float = 20.0) -> list[MAVLinkMessage]:
    """Download a plan like MAVSDK does (REQUEST_LIST, REQUEST_INT per seq, final ACK)."""
    link.send(m.MAVLink_mission_request_list_message(target, 1, mission_type))
    got: list[MAVLinkMessage] = []
    count: int | None = None
    end_s = link.now_s + timeout_s
    while link.now_s < end_s:
        for msg in link.run(link.step_s):
            if msg.get_srcSystem() != target:
                continue
            if msg.get_type() == "MISSION_COUNT":
                count = msg.count
            elif msg.get_type() in ("MISSION_ITEM_INT", "MISSION_ITEM") and msg.seq == len(got):
                got.append(msg)
            else:
                continue
            if count is not None and len(got) == count:
                link.send(m.MAVLink_mission_ack_message(target, 1, m.MAV_MISSION_ACCEPTED, mission_type))
                return got
            if count is not None:
                link.send(m.MAVLink_mission_request_int_message(target, 1, len(got), mission_type))
    raise AssertionError(f"download of type {mission_type} from {target} did not finish: {len(got)}/{count}")


def acks(link: MemoryLink, since: int = 0) -> list[int]:
    return [int(msg.type) for msg in link.of_type("MISSION_ACK", since)]
