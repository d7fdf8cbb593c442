"""Who a datagram is for, read from its raw bytes: a simulation shortcut, not a behaviour.

MAVSDK sends every message to every remote on a connection, so with ten mocks on one GCS port each
mock sees ten times its own traffic and must drop what is addressed to other systems (as a real
autopilot does, in C, for next to nothing). Decoding all of it with pymavlink made the one mock process
serving the whole fleet the slowest party in the upload benchmark. ``peek_target_system`` reads the
``target_system`` byte straight from a datagram that holds exactly one MAVLink frame, so a mock can drop
other systems' messages undecoded; anything it cannot read that way is decoded as before.
"""

from __future__ import annotations

import re
import struct
from functools import cache

from sitl_mocks.dialect import mavlink

_V2_MAGIC = 0xFD
_V1_MAGIC = 0xFE
_V2_HEADER = 10
_V1_HEADER = 6
_CRC = 2
_SIGNATURE = 13
_SIGNED = 0x01  # MAVLINK_IFLAG_SIGNED
_TOKEN = re.compile(r"(\d*)([a-zA-Z?])")


@cache
def _target_offset(msgid: int) -> int | None:
    """Byte offset of ``target_system`` in the message's payload, None if it has no such field."""
    cls = mavlink.mavlink_map.get(msgid)
    if cls is None or "target_system" not in cls.ordered_fieldnames:
        return None
    tokens = ["".join(t) for t in _TOKEN.findall(cls.unpacker.format)]
    index = cls.ordered_fieldnames.index("target_system")
    return struct.calcsize("<" + "".join(tokens[:index]))


def peek_target_system(datagram: bytes) -> int | None:
    """``target_system`` of the single MAVLink frame in ``datagram`` (0 when the field was truncated
    away, as MAVLink 2 does with trailing zeros), or None when that cannot be told without decoding."""
    if len(datagram) < _V1_HEADER + _CRC:
        return None
    if datagram[0] == _V2_MAGIC and len(datagram) >= _V2_HEADER + _CRC:
        payload_len, flags = datagram[1], datagram[2]
        frame_len = _V2_HEADER + payload_len + _CRC + (_SIGNATURE if flags & _SIGNED else 0)
        msgid = datagram[7] | datagram[8] << 8 | datagram[9] << 16
        start = _V2_HEADER
    elif datagram[0] == _V1_MAGIC:
        payload_len = datagram[1]
        frame_len = _V1_HEADER + payload_len + _CRC
        msgid, start = datagram[5], _V1_HEADER
    else:
        return None
    if frame_len != len(datagram):
        return None  # several frames, or a broken one: let the parser decide
    offset = _target_offset(msgid)
    if offset is None:
        return None
    return datagram[start + offset] if offset < payload_len else 0
