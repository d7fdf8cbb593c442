"""How PX4 and ArduPilot differ in the mission protocol (see the reference tables, section 4)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from sitl_mocks.checks import check_ardupilot, check_px4
from sitl_mocks.dialect import mavlink as m
from sitl_mocks.items import Item, normalise_ardupilot, normalise_px4

PX4_MAIN_AUTO = 4
PX4_SUB_LOITER = 3
PX4_SUB_MISSION = 4
PX4_SUB_RTL = 5
PX4_SUB_LAND = 6
COPTER_STABILIZE = 0
COPTER_AUTO = 3
COPTER_GUIDED = 4
COPTER_LOITER = 5
COPTER_RTL = 6
COPTER_LAND = 9
COPTER_BRAKE = 17
# what a DO_SET_MODE asks for, by flavour: "mission", "land", "rtl" or "hold" (any other mode)
_PX4_SUBMODES = {PX4_SUB_MISSION: "mission", PX4_SUB_LAND: "land", PX4_SUB_RTL: "rtl"}
_COPTER_MODES = {COPTER_AUTO: "mission", COPTER_LAND: "land", COPTER_RTL: "rtl"}


@dataclass(frozen=True, slots=True)
class Flavour:
    """The behaviour that tells the two autopilots apart.

    request_int: item requests use MISSION_REQUEST_INT (PX4) or the old MISSION_REQUEST (ArduPilot).
    rerequest_s: a missing item is requested again after this long.
    upload_timeout_s: an upload with no progress for this long is abandoned (ArduPilot then sends
        OPERATION_CANCELLED and "Mission upload timeout"; PX4 just says "Operation timeout").
    home_at_seq0: mission item 0 is home (ArduPilot).
    atomic_mission: the old mission survives a failed upload (PX4), or is overwritten item by item (ArduPilot).
    busy_result: the answer to a second uploader during a transfer.
    stateful_download: the vehicle tracks a download and only serves the expected seq (PX4).
    refused: COMMAND_ACK result of an arm, disarm or mission start the vehicle refuses (PX4 Commander
        TEMPORARILY_REJECTED, ArduPilot FAILED).
    disarm_after_land_s: simulated seconds on the ground after a landing before it disarms itself.
    """

    name: str
    autopilot: int
    request_int: bool
    rerequest_s: float
    upload_timeout_s: float
    download_timeout_s: float
    home_at_seq0: bool
    atomic_mission: bool
    busy_result: int
    stateful_download: bool
    check: Callable[[Item, int], int]
    normalise: Callable[[Item], Item]
    refused: int = m.MAV_RESULT_FAILED  # COMMAND_ACK of an arm/disarm/mode change the vehicle refuses
    disarm_after_land_s: float = 1.0

    def mission_mode(self) -> int:
        """HEARTBEAT.custom_mode while flying the mission."""
        if self.autopilot == m.MAV_AUTOPILOT_PX4:
            return (PX4_MAIN_AUTO << 16) | (PX4_SUB_MISSION << 24)
        return COPTER_AUTO

    def idle_mode(self) -> int:
        """HEARTBEAT.custom_mode on the ground / holding."""
        if self.autopilot == m.MAV_AUTOPILOT_PX4:
            return (PX4_MAIN_AUTO << 16) | (PX4_SUB_LOITER << 24)
        return COPTER_STABILIZE

    def land_mode(self) -> int:
        if self.autopilot == m.MAV_AUTOPILOT_PX4:
            return (PX4_MAIN_AUTO << 16) | (PX4_SUB_LAND << 24)
        return COPTER_LAND

    def rtl_mode(self) -> int:
        if self.autopilot == m.MAV_AUTOPILOT_PX4:
            return (PX4_MAIN_AUTO << 16) | (PX4_SUB_RTL << 24)
        return COPTER_RTL

    def hold_mode(self) -> int:
        """HEARTBEAT.custom_mode when the mission ends in the air (PX4 AUTO.LOITER; ArduCopter stays in AUTO)."""
        return self.idle_mode() if self.autopilot == m.MAV_AUTOPILOT_PX4 else COPTER_AUTO

    def custom_mode_of(self, param2: float, param3: float) -> int:
        """HEARTBEAT.custom_mode for MAV_CMD_DO_SET_MODE(custom main/sub mode in p2/p3)."""
        if self.autopilot == m.MAV_AUTOPILOT_PX4:
            return (int(param2) << 16) | (int(param3) << 24)
        return int(param2)

    def requested(self, param2: float, param3: float) -> str:
        """What MAV_CMD_DO_SET_MODE asks for: "mission", "land", "rtl" or "hold"."""
        if self.autopilot == m.MAV_AUTOPILOT_PX4:
            return _PX4_SUBMODES.get(int(param3), "hold") if int(param2) == PX4_MAIN_AUTO else "hold"
        return _COPTER_MODES.get(int(param2), "hold")

    def is_mission_mode_command(self, param2: float, param3: float) -> bool:
        """Whether MAV_CMD_DO_SET_MODE(custom main/sub mode in p2/p3) selects the mission mode."""
        return self.requested(param2, param3) == "mission"


PX4 = Flavour(
    name="px4",
    autopilot=m.MAV_AUTOPILOT_PX4,
    request_int=True,
    rerequest_s=0.25,  # MAVLINK_MISSION_RETRY_TIMEOUT_DEFAULT
    upload_timeout_s=5.0,  # MAVLINK_MISSION_PROTOCOL_TIMEOUT_DEFAULT
    download_timeout_s=5.0,
    home_at_seq0=False,
    atomic_mission=True,
    busy_result=m.MAV_MISSION_ERROR,
    stateful_download=True,
    check=check_px4,
    normalise=normalise_px4,
    refused=m.MAV_RESULT_TEMPORARILY_REJECTED,  # Commander: arming/disarming denied
    disarm_after_land_s=2.0,  # COM_DISARM_LAND
)

ARDUPILOT = Flavour(
    name="ardupilot",
    autopilot=m.MAV_AUTOPILOT_ARDUPILOTMEGA,
    request_int=False,
    rerequest_s=1.0,  # 1000 ms + stream slowdown (none here)
    upload_timeout_s=8.0,  # upload_timeout_ms
    download_timeout_s=0.0,  # downloads are stateless
    home_at_seq0=True,
    atomic_mission=False,
    busy_result=m.MAV_MISSION_DENIED,
    stateful_download=False,
    check=check_ardupilot,
    normalise=normalise_ardupilot,
    refused=m.MAV_RESULT_FAILED,  # GCS_MAVLINK: arming checks failed / set_mode refused
    disarm_after_land_s=1.0,
)

FLAVOURS = {PX4.name: PX4, ARDUPILOT.name: ARDUPILOT}
