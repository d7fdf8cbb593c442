"""COMMAND_LONG / COMMAND_INT handling: capabilities, arming, mode changes (mission, land, RTL, hold),
mission start and current item.

Each handler returns the MAV_RESULT for the COMMAND_ACK; commands without a handler are answered
UNSUPPORTED, as both autopilots do for commands they do not know.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

from sitl_mocks.dialect import MAVLinkMessage
from sitl_mocks.dialect import mavlink as m
from sitl_mocks.flavour import Flavour
from sitl_mocks.spec import VehicleSpec


class Commandable(Protocol):
    """What the command handlers need of a vehicle (``sitl_mocks.vehicle.MockVehicle`` is one)."""

    spec: VehicleSpec
    flavour: Flavour

    def send(self, msg: MAVLinkMessage) -> None: ...

    def home_position(self) -> MAVLinkMessage: ...

    def start_mission(self, first_seq: int | None, now_s: float) -> int: ...

    def set_mode(self, param2: float, param3: float, now_s: float) -> int: ...

    def arm(self, on: bool, force: bool, now_s: float) -> int: ...

    def land(self, now_s: float) -> int: ...

    def return_to_launch(self, now_s: float) -> int: ...

    def set_current(self, seq: int, now_s: float) -> int: ...

    def set_position_interval(self, interval_s: float | None) -> None: ...


Handler = Callable[[Commandable, MAVLinkMessage, float], int]

CAPABILITIES = (
    m.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | m.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | m.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    | m.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
    | m.MAV_PROTOCOL_CAPABILITY_MAVLINK2
)


def autopilot_version(vehicle: Commandable) -> MAVLinkMessage:
    caps = CAPABILITIES | (m.MAV_PROTOCOL_CAPABILITY_MISSION_INT if vehicle.spec.faults.mission_int_capability else 0)
    return m.MAVLink_autopilot_version_message(
        caps, 0x01_0E_00_FF, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, vehicle.spec.system_id
    )


def _request_message(vehicle: Commandable, msg: MAVLinkMessage, now_s: float) -> int:
    wanted = int(msg.param1)
    if wanted == m.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
        vehicle.send(autopilot_version(vehicle))
        return m.MAV_RESULT_ACCEPTED
    if wanted == m.MAVLINK_MSG_ID_HOME_POSITION:
        vehicle.send(vehicle.home_position())
        return m.MAV_RESULT_ACCEPTED
    return m.MAV_RESULT_UNSUPPORTED


def _request_capabilities(vehicle: Commandable, msg: MAVLinkMessage, now_s: float) -> int:
    vehicle.send(autopilot_version(vehicle))
    return m.MAV_RESULT_ACCEPTED


def _set_message_interval(vehicle: Commandable, msg: MAVLinkMessage, now_s: float) -> int:
    """MAV_CMD_SET_MESSAGE_INTERVAL: p1 message id, p2 interval in us (0: the default rate, -1: stop). Both
    autopilots honour it per stream; the mock honours it for GLOBAL_POSITION_INT and accepts it for the rest
    (which keep their fixed rates)."""
    if int(msg.param1) != m.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
        return m.MAV_RESULT_ACCEPTED
    interval_us = msg.param2
    if interval_us < -1:
        return m.MAV_RESULT_DENIED
    vehicle.set_position_interval(None if interval_us == -1 else (interval_us / 1e6 if interval_us > 0 else 0.0))
    return m.MAV_RESULT_ACCEPTED


def _set_mode(vehicle: Commandable, msg: MAVLinkMessage, now_s: float) -> int:
    return vehicle.set_mode(msg.param2, msg.param3, now_s)


def _mission_start(vehicle: Commandable, msg: MAVLinkMessage, now_s: float) -> int:
    first = int(msg.param1)
    return vehicle.start_mission(first if first > 0 else None, now_s)


def _set_current(vehicle: Commandable, msg: MAVLinkMessage, now_s: float) -> int:
    return vehicle.set_current(int(msg.param1), now_s)


FORCE_MAGIC = 21196  # COMPONENT_ARM_DISARM p2: arm/disarm even if the checks say no (disarm in the air)


def _arm(vehicle: Commandable, msg: MAVLinkMessage, now_s: float) -> int:
    return vehicle.arm(msg.param1 >= 0.5, msg.param2 == FORCE_MAGIC, now_s)


def _land(vehicle: Commandable, msg: MAVLinkMessage, now_s: float) -> int:
    return vehicle.land(now_s)


def _return_to_launch(vehicle: Commandable, msg: MAVLinkMessage, now_s: float) -> int:
    return vehicle.return_to_launch(now_s)


HANDLERS: dict[int, Handler] = {
    m.MAV_CMD_REQUEST_MESSAGE: _request_message,
    m.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: _request_capabilities,
    m.MAV_CMD_SET_MESSAGE_INTERVAL: _set_message_interval,
    m.MAV_CMD_DO_SET_MODE: _set_mode,
    m.MAV_CMD_MISSION_START: _mission_start,
    m.MAV_CMD_DO_SET_MISSION_CURRENT: _set_current,
    m.MAV_CMD_COMPONENT_ARM_DISARM: _arm,
    m.MAV_CMD_NAV_LAND: _land,
    m.MAV_CMD_NAV_RETURN_TO_LAUNCH: _return_to_launch,
}


def handle_command(vehicle: Commandable, msg: MAVLinkMessage, partner: tuple[int, int], now_s: float) -> None:
    handler = HANDLERS.get(msg.command)
    result = handler(vehicle, msg, now_s) if handler is not None else m.MAV_RESULT_UNSUPPORTED
    vehicle.send(m.MAVLink_command_ack_message(msg.command, result, 0, 0, partner[0], partner[1]))
