"""A vehicle's link as its heartbeats tell it: connected or lost, and how long ago it was last heard.

``HeartbeatWatch`` subscribes to one system's HEARTBEAT through MAVSDK's MavlinkDirect plugin (MAVSDK
delivers each system's messages only to that system's plugins) and keeps the time of the last one. The
callback runs on MAVSDK's receive thread and only stores a float, so readers on any thread (the daemon's
``status``) see a consistent value without a lock.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

from mavsdk.asyncio import System
from mavsdk.plugins.mavlink_direct import MavlinkDirect


@dataclass(frozen=True, slots=True)
class LinkState:
    """One MAVLink system's link, from its heartbeats.

    connected: a HEARTBEAT came within ``heartbeat_timeout_s`` (``[uplink]``).
    heartbeat_age_s: seconds since the last HEARTBEAT (``None``: none heard since the fleet opened).
    autopilot: what its HEARTBEAT says it is (``px4``, ``ardupilot``, ...).
    """

    system_id: int
    connected: bool
    heartbeat_age_s: float | None
    autopilot: str


class HeartbeatWatch:
    """The time of the last HEARTBEAT of one system (monotonic seconds; -inf: none yet)."""

    def __init__(self, system: System, heard: bool) -> None:
        self.last_heartbeat_s = time.monotonic() if heard else -math.inf
        self._plugin = MavlinkDirect(system._system)
        self._plugin.subscribe_message("HEARTBEAT", self._on_heartbeat)

    def _on_heartbeat(self, _message: Any, _user_data: Any = None) -> None:
        """MAVSDK's receive thread: one float store, nothing else."""
        self.last_heartbeat_s = time.monotonic()

    def state(self, system_id: int, autopilot: str, timeout_s: float, now_s: float) -> LinkState:
        age_s = now_s - self.last_heartbeat_s
        heard = math.isfinite(age_s)
        return LinkState(system_id, heard and age_s <= timeout_s, max(0.0, age_s) if heard else None, autopilot)
