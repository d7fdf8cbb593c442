"""Mission-protocol messages MAVSDK's mission_raw plugin does not send, sent with its MAVLink-direct plugin.

- ``MISSION_CLEAR_ALL`` for the geofence and rally types (mission_raw only clears missions).
- ``MISSION_ACK(OPERATION_CANCELLED)`` after MAVSDK has given up on a transfer: the mission protocol's
  cancel. PX4 otherwise stays busy with the dead transfer for its 5 s protocol timeout and refuses
  the retry with MAV_MISSION_ERROR (ArduPilot lets the same GCS restart anyway).
"""

from __future__ import annotations

import asyncio
import json
import logging
from typing import Any

from mavsdk.asyncio import System
from mavsdk.plugins.mavlink_direct import MavlinkDirect, MavlinkDirectError, MavlinkMessage

logger = logging.getLogger(__name__)

GCS_SYSTEM_ID = 245  # MAVSDK's ground-station identity (ComponentType.GROUND_STATION)
GCS_COMPONENT_ID = 190
AUTOPILOT_COMPONENT_ID = 1
MAV_MISSION_ACCEPTED = 0
MAV_MISSION_OPERATION_CANCELLED = 15
# MAV_MISSION_RESULT -> the MissionRawResult name MAVSDK would report (mission_raw_impl convert_result)
RESULT_NAMES = {
    0: "SUCCESS",
    1: "PROTOCOL_ERROR",
    2: "UNSUPPORTED",
    3: "UNSUPPORTED",
    4: "TOO_MANY_MISSION_ITEMS",
    13: "INVALID_SEQUENCE",
    14: "DENIED",
    15: "TRANSFER_CANCELLED",
}


def result_name(mav_mission_result: int) -> str:
    if 5 <= mav_mission_result <= 12:
        return "INVALID_ARGUMENT"
    return RESULT_NAMES.get(mav_mission_result, "UNKNOWN")


class DirectMissionMessages:
    def __init__(self, system: System, system_id: int) -> None:
        self.system_id = system_id
        self._plugin = MavlinkDirect(system._system)

    async def clear(self, mission_type: int, timeout_s: float) -> str:
        """MISSION_CLEAR_ALL(mission_type); the answer as a MissionRawResult name (``TIMEOUT``: none)."""
        loop = asyncio.get_running_loop()
        answer: asyncio.Future[int] = loop.create_future()

        def on_ack(msg: Any, _user_data: Any = None) -> None:  # MAVSDK's thread
            fields = json.loads(msg.fields_json)
            if msg.system_id == self.system_id and fields.get("mission_type") == mission_type:
                try:
                    loop.call_soon_threadsafe(_settle, answer, int(fields["type"]))
                except RuntimeError:
                    pass  # loop closed

        handle = self._plugin.subscribe_message("MISSION_ACK", on_ack)
        try:
            self._send("MISSION_CLEAR_ALL", mission_type=mission_type)
            return result_name(await asyncio.wait_for(answer, timeout_s))
        except TimeoutError:
            return "TIMEOUT"
        finally:
            self._plugin.unsubscribe_message(handle)

    def cancel(self, mission_type: int) -> None:
        """Tell the vehicle to drop any transfer of ``mission_type`` with us (no answer is expected)."""
        self._send("MISSION_ACK", type=MAV_MISSION_OPERATION_CANCELLED, mission_type=mission_type)

    def _send(self, name: str, **fields: int) -> None:
        body = {"target_system": self.system_id, "target_component": AUTOPILOT_COMPONENT_ID, **fields}
        message = MavlinkMessage(
            message_name=name,
            system_id=GCS_SYSTEM_ID,
            component_id=GCS_COMPONENT_ID,
            target_system_id=self.system_id,
            target_component_id=AUTOPILOT_COMPONENT_ID,
            fields_json=json.dumps(body),
        )
        try:
            self._plugin.send_message(message)
        except MavlinkDirectError as err:
            logger.warning("system %d: could not send %s: %s", self.system_id, name, err)


def _settle(future: asyncio.Future[int], value: int) -> None:
    if not future.done():
        future.set_result(value)
