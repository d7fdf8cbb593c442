"""One mock autopilot: bytes in, bytes out, driven by an explicit clock (no sockets, no threads).

``receive(data, now_s)`` parses datagrams and handles the messages addressed to this vehicle,
``tick(now_s)`` runs its timers (heartbeat, re-requests, timeouts, mission flight, MISSION_CURRENT),
``take_outgoing()`` hands over the datagrams it produced. Transports (in memory or UDP) and the link
faults live outside this class.
"""

from __future__ import annotations

import logging
import math
from collections import Counter
from collections.abc import Callable

from sitl_mocks.addressing import peek_target_system
from sitl_mocks.commands import handle_command
from sitl_mocks.dialect import GCS_COMPONENT_IDS, MISSION_TYPES, MAVLink, MAVLinkMessage
from sitl_mocks.dialect import mavlink as m
from sitl_mocks.download import DownloadSender
from sitl_mocks.flavour import FLAVOURS
from sitl_mocks.flight import FlightSim, Mode, Rates
from sitl_mocks.items import item_from_float_message, item_from_int_message
from sitl_mocks.outbox import Address, ack
from sitl_mocks.spec import NO_FAULT, VehicleSpec
from sitl_mocks.store import PlanStore
from sitl_mocks.upload import UploadReceiver

logger = logging.getLogger(__name__)

MISSION_CURRENT_INTERVAL_S = 1.0
POSITION_INTERVAL_S = 0.2  # GLOBAL_POSITION_INT at 5 Hz (wall clock), like PX4's and ArduPilot's default streams
STATUS_INTERVAL_S = 1.0  # SYS_STATUS, BATTERY_STATUS, EXTENDED_SYS_STATE (also sent on a landed-state change)
HOME_INTERVAL_S = 2.0
CELLS = 4  # a 4S LiPo: 4.2 V per cell full, 3.5 V empty
CAPACITY_MAH = 5000.0
CURRENT_IN_AIR_CA = 1500  # 15 A hovering / cruising
CURRENT_ON_GROUND_CA = 50
_SENSORS = 0x1 | 0x2 | 0x4 | 0x8 | 0x20 | 0x2000000  # gyro, accel, mag, baro, GPS, battery
# per-item messages, summarised by the upload/download events instead of one event each
_CHATTY = frozenset({"MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"})
REACHED_REPEATS = 10  # PX4 repeats the last MISSION_ITEM_REACHED with its 1 Hz stream


class MockVehicle:
    def __init__(self, spec: VehicleSpec, on_event: Callable[[str], None] | None = None) -> None:
        self.spec = spec
        self.flavour = FLAVOURS[spec.flavour]
        self.on_event = on_event
        self.mav = MAVLink(None, spec.system_id, spec.component_id)
        self.mav.robust_parsing = True
        self.store = PlanStore(spec, self.flavour)
        self.receiver = UploadReceiver(self.flavour, self.store, spec.faults, self)
        self.sender = DownloadSender(self.flavour, self.store, self)
        rates = Rates(
            spec.default_speed_m_s,
            spec.climb_rate_m_s,
            spec.descent_rate_m_s,
            spec.rtl_alt_m,
            spec.endurance_s,
            spec.battery_pct,
            self.flavour.disarm_after_land_s,
        )
        self.flight = FlightSim(
            spec.home_lat_deg, spec.home_lon_deg, spec.default_speed_m_s, spec.time_scale, spec.home_alt_amsl_m, rates
        )
        self.custom_mode = self.flavour.idle_mode()
        self.silent = False
        self.received: Counter[str] = Counter()  # message types handled (addressed to us or broadcast)
        self.ignored_for_others = 0  # messages whose target_system is another vehicle
        self.statustexts: list[str] = []
        self._out: list[bytes] = []
        self._telemetry_out: list[bytes] = []
        self._next_heartbeat_s = 0.0
        self._next_current_s = 0.0
        self._next_position_s = 0.0
        self.position_interval_s: float | None = POSITION_INTERVAL_S  # None: stopped (SET_MESSAGE_INTERVAL -1)
        self._next_status_s = 0.0
        self._next_home_s = 0.0
        self._boot_s: float | None = None
        self._reached_repeats = 0
        self._now_s = 0.0
        self._dispatch: dict[str, Callable[[MAVLinkMessage, Address, float], None]] = {
            "MISSION_COUNT": self._on_count,
            "MISSION_ITEM_INT": self._on_item_int,
            "MISSION_ITEM": self._on_item_float,
            "MISSION_REQUEST_LIST": self._on_request_list,
            "MISSION_REQUEST_INT": self._on_request,
            "MISSION_REQUEST": self._on_request,
            "MISSION_ACK": self._on_ack,
            "MISSION_CLEAR_ALL": self._on_clear_all,
            "MISSION_SET_CURRENT": self._on_set_current,
            "COMMAND_LONG": self._on_command,
            "COMMAND_INT": self._on_command,
        }

    # --- I/O -------------------------------------------------------------------------------------
    def wants(self, data: bytes) -> bool:
        """False for a datagram addressed to another system: what ``_addressed_to_us`` would conclude,
        read without decoding (each of many mocks on one port sees everyone's traffic)."""
        target = peek_target_system(data)
        if target is not None and target not in (0, self.spec.system_id):
            self.ignored_for_others += 1
            return False
        return True

    def receive(self, data: bytes, now_s: float) -> None:
        if self.silent or not self.wants(data):
            return
        for msg in self.mav.parse_buffer(data) or ():
            self.handle(msg, now_s)

    def handle(self, msg: MAVLinkMessage, now_s: float) -> None:
        self._now_s = now_s
        kind = msg.get_type()
        handler = self._dispatch.get(kind)
        if handler is None or not self._addressed_to_us(msg):
            return
        self.received[kind] += 1
        if kind not in _CHATTY:
            self.event(f"received {_describe(msg)} from {msg.get_srcSystem()}/{msg.get_srcComponent()}")
        handler(msg, (msg.get_srcSystem(), msg.get_srcComponent()), now_s)
        self._check_silence()

    def take_outgoing(self) -> list[bytes]:
        protocol, telemetry = self.take_outgoing_split()
        return protocol + telemetry

    def take_outgoing_split(self) -> tuple[list[bytes], list[bytes]]:
        """The protocol datagrams and the flight telemetry ones (kept apart so that a faulty link draws its
        random losses for telemetry from another stream, leaving the protocol's draws as they were)."""
        out, self._out = self._out, []
        telemetry, self._telemetry_out = self._telemetry_out, []
        return out, telemetry

    def send_telemetry(self, msg: MAVLinkMessage) -> None:
        if not self.silent:
            self._telemetry_out.append(msg.pack(self.mav))

    def send(self, msg: MAVLinkMessage) -> None:
        if not self.silent:
            self._out.append(msg.pack(self.mav))

    def statustext(self, severity: int, text: str) -> None:
        self.statustexts.append(text)
        self.send(m.MAVLink_statustext_message(severity, text.encode()[:50]))
        self.event(f"STATUSTEXT {text!r}")

    def event(self, text: str) -> None:
        logger.debug("%s: %s", self.spec.label, text)
        if self.on_event is not None:
            self.on_event(f"{self.spec.label}: {text}")

    def _addressed_to_us(self, msg: MAVLinkMessage) -> bool:
        target = getattr(msg, "target_system", 0)
        if target not in (0, self.spec.system_id):
            self.ignored_for_others += 1
            return False
        component = getattr(msg, "target_component", 0)
        return component in GCS_COMPONENT_IDS or component == self.spec.component_id

    def _check_silence(self) -> None:
        k = self.spec.faults.silent_after_items
        if k != NO_FAULT and self.receiver.items_received >= k and not self.silent:
            self.event(f"going silent after {k} items")
            self.silent = True

    # --- mission protocol ------------------------------------------------------------------------
    def _on_count(self, msg: MAVLinkMessage, partner: Address, now_s: float) -> None:
        if msg.mission_type not in MISSION_TYPES:
            ack(self, partner, m.MAV_MISSION_UNSUPPORTED, msg.mission_type)
            return
        other_busy = self.sender.busy and self.flavour.stateful_download
        self.receiver.on_count(partner, msg.mission_type, msg.count, now_s, other_busy)

    def _on_item_int(self, msg: MAVLinkMessage, partner: Address, now_s: float) -> None:
        self.receiver.on_item(partner, item_from_int_message(msg), now_s)

    def _on_item_float(self, msg: MAVLinkMessage, partner: Address, now_s: float) -> None:
        self.receiver.on_item(partner, item_from_float_message(msg), now_s)

    def _on_request_list(self, msg: MAVLinkMessage, partner: Address, now_s: float) -> None:
        if msg.mission_type not in MISSION_TYPES:
            ack(self, partner, m.MAV_MISSION_UNSUPPORTED, msg.mission_type)
            return
        if self.flavour.stateful_download and not self.receiver.busy:
            self.receiver.forget_completed()
        self.sender.on_request_list(partner, msg.mission_type, now_s, self.receiver.busy)

    def _on_request(self, msg: MAVLinkMessage, partner: Address, now_s: float) -> None:
        as_int = msg.get_type() == "MISSION_REQUEST_INT"
        self.sender.on_request(partner, msg.seq, msg.mission_type, as_int, now_s, self.receiver.busy)

    def _on_ack(self, msg: MAVLinkMessage, partner: Address, now_s: float) -> None:
        if msg.type == m.MAV_MISSION_OPERATION_CANCELLED:
            self.receiver.on_cancel(partner)
        self.sender.on_ack(partner, msg.mission_type)

    def _on_clear_all(self, msg: MAVLinkMessage, partner: Address, now_s: float) -> None:
        mission_type = msg.mission_type
        if self.flavour.stateful_download:  # PX4: one mission manager, 255 = all types
            if self.receiver.busy or self.sender.busy:
                self.statustext(m.MAV_SEVERITY_CRITICAL, "WPM: IGN CLEAR CMD: Busy")
                return
            result = m.MAV_MISSION_ACCEPTED if mission_type in (*MISSION_TYPES, 255) else m.MAV_MISSION_ERROR
        elif mission_type not in MISSION_TYPES:
            result = m.MAV_MISSION_UNSUPPORTED  # ArduPilot has no protocol object for 255
        elif self.receiver.busy or (mission_type == 0 and self.flight.flying):
            result = m.MAV_MISSION_ERROR  # AP_Mission::clear() refuses while the mission runs
        else:
            result = m.MAV_MISSION_ACCEPTED
        if result == m.MAV_MISSION_ACCEPTED:
            self.store.clear(mission_type)
            self.event(f"cleared mission type {mission_type}")
        ack(self, partner, result, mission_type)

    def _on_set_current(self, msg: MAVLinkMessage, partner: Address, now_s: float) -> None:
        self.set_current(msg.seq, now_s)

    def _on_command(self, msg: MAVLinkMessage, partner: Address, now_s: float) -> None:
        handle_command(self, msg, partner, now_s)

    # --- flight ----------------------------------------------------------------------------------
    @property
    def armed(self) -> bool:
        return self.flight.armed

    def _has_mission(self) -> bool:
        return self.store.count(0) > (1 if self.flavour.home_at_seq0 else 0)

    def start_mission(self, first_seq: int | None, now_s: float) -> int:
        count = self.store.count(0)
        first = self.store.current_seq if first_seq is None else first_seq
        if first_seq is None and self.flight.finished:
            first = 0  # a finished mission starts again from its first item (ArduPilot's AP_Mission::resume; PX4)
        if self.flavour.home_at_seq0:
            first = max(first, 1)
        if first >= count:
            self.statustext(m.MAV_SEVERITY_CRITICAL, "Mission rejected: no mission")
            return m.MAV_RESULT_DENIED
        if self.flavour.home_at_seq0 and self.armed and not self.flight.in_air and not self._takeoff_first(first):
            self.statustext(m.MAV_SEVERITY_CRITICAL, "Auto: Missing Takeoff Cmd")  # ModeAuto::init
            return self.flavour.refused
        self.custom_mode = self.flavour.mission_mode()
        self.flight.start(first, now_s)
        self.store.current_seq = first  # what MISSION_CURRENT says, and where a start right after this one resumes
        self.event(f"mission started at item {first} of {count}")
        self._send_mission_current()
        return m.MAV_RESULT_ACCEPTED

    def _takeoff_first(self, first: int) -> bool:
        """Whether the first navigation item (MAV_CMD_NAV_*, ids below 100) from ``first`` on is a takeoff."""
        nav = (it.command for it in self.store.items(0)[first:] if it.command < 100)
        return next(nav, None) == m.MAV_CMD_NAV_TAKEOFF

    def hold(self) -> None:
        self.flight.pause()
        self.custom_mode = self.flavour.idle_mode()

    def set_mode(self, param2: float, param3: float, now_s: float) -> int:
        wanted = self.flavour.requested(param2, param3)
        if wanted == "mission":
            return self.start_mission(None, now_s)
        if wanted == "land":
            return self.land(now_s)
        if wanted == "rtl":
            return self.return_to_launch(now_s)
        self.flight.pause()
        self.custom_mode = self.flavour.custom_mode_of(param2, param3)
        return m.MAV_RESULT_ACCEPTED

    def land(self, now_s: float) -> int:
        self.flight.land(now_s)
        self.custom_mode = self.flavour.land_mode()
        self.event("landing")
        return m.MAV_RESULT_ACCEPTED

    def return_to_launch(self, now_s: float) -> int:
        self.flight.return_to_launch(now_s)
        self.custom_mode = self.flavour.rtl_mode()
        self.event("returning to launch")
        return m.MAV_RESULT_ACCEPTED

    def arm(self, on: bool, force: bool, now_s: float) -> int:
        if on == self.armed:
            return m.MAV_RESULT_ACCEPTED
        px4 = not self.flavour.home_at_seq0
        if on:
            if not force and not self._has_mission():
                text = "Arming denied: no valid mission" if px4 else "PreArm: Mode requires mission"
                self.statustext(m.MAV_SEVERITY_CRITICAL, text)
                return self.flavour.refused
            if not force and self.flight.battery_pct <= 0:
                self.statustext(
                    m.MAV_SEVERITY_CRITICAL, "Arming denied: battery empty" if px4 else "PreArm: Battery low"
                )
                return self.flavour.refused
            self.flight.arm(now_s)
            self.event("armed")
            return m.MAV_RESULT_ACCEPTED
        if self.flight.in_air and not force:
            self.statustext(m.MAV_SEVERITY_CRITICAL, "Disarming denied: not landed" if px4 else "Disarm: not landed")
            return self.flavour.refused
        self.flight.disarm()
        self.event("disarmed")
        return m.MAV_RESULT_ACCEPTED

    def set_current(self, seq: int, now_s: float) -> int:
        if not 0 <= seq < self.store.count(0):
            self.statustext(m.MAV_SEVERITY_CRITICAL, "WPM: WP CURR CMD: Not in list")
            return m.MAV_RESULT_DENIED
        self.store.current_seq = seq
        self.flight.set_current(seq)
        self._send_mission_current()
        return m.MAV_RESULT_ACCEPTED

    def set_position_interval(self, interval_s: float | None) -> None:
        """GLOBAL_POSITION_INT every ``interval_s`` (0: the default 5 Hz; None: not at all)."""
        self.position_interval_s = interval_s if interval_s != 0.0 else POSITION_INTERVAL_S
        self._next_position_s = self._now_s

    def home_position(self) -> MAVLinkMessage:
        home = self.store.home
        alt_mm = round(home.z * 1000)
        return m.MAVLink_home_position_message(home.x, home.y, alt_mm, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0)

    # --- timers ----------------------------------------------------------------------------------
    def tick(self, now_s: float) -> None:
        self._now_s = now_s
        if self.silent:
            return
        if now_s >= self._next_heartbeat_s:
            self._next_heartbeat_s = now_s + self.spec.heartbeat_interval_s
            self.send(self._heartbeat())
        self.receiver.tick(now_s)
        self.sender.tick(now_s)
        self._fly(now_s)
        if now_s >= self._next_current_s:
            self._send_mission_current()
            self._repeat_reached()
        self._telemetry(now_s)

    def _fly(self, now_s: float) -> None:
        items = self.store.items(0) if self.flight.flying else ()  # (the copy costs: only when flying)
        events = self.flight.step(items, now_s)
        for seq in events.reached:
            self.send(m.MAVLink_mission_item_reached_message(seq))
            self.event(f"reached item {seq}")
            self._reached_repeats = 0
        if events.current_changed or events.reached:
            self.store.current_seq = self.flight.current_seq
            self._send_mission_current()
        if events.took_off or events.landed:
            self.event("took off" if events.took_off else "landed")
            self.send_telemetry(self._extended_sys_state())
        if events.disarmed:
            self.event("disarmed after landing")
        if self.flight.finished and self.flight.flying:
            self.event("mission complete")
            self.flight.pause()
            if self.flight.in_air or not self.flavour.home_at_seq0:
                self.custom_mode = self.flavour.hold_mode()  # PX4 AUTO.LOITER; ArduCopter stays in AUTO

    def _telemetry(self, now_s: float) -> None:
        if self._boot_s is None:
            self._boot_s = now_s
        if self.position_interval_s is not None and now_s >= self._next_position_s:
            self._next_position_s = now_s + self.position_interval_s
            self.send_telemetry(self._global_position(now_s))
        if now_s >= self._next_status_s:
            self._next_status_s = now_s + STATUS_INTERVAL_S
            self.send_telemetry(self._extended_sys_state())
            self.send_telemetry(self._sys_status())
            self.send_telemetry(self._battery_status())
        if now_s >= self._next_home_s:
            self._next_home_s = now_s + HOME_INTERVAL_S
            self.send_telemetry(self.home_position())

    def _global_position(self, now_s: float) -> MAVLinkMessage:
        f = self.flight
        vn, ve, vd = f.velocity_m_s
        boot_ms = round((now_s - (self._boot_s or now_s)) * 1000) & 0xFFFFFFFF
        hdg = round(math.degrees(math.atan2(ve, vn)) % 360 * 100) if math.hypot(vn, ve) > 0.1 else 0xFFFF
        return m.MAVLink_global_position_int_message(
            boot_ms,
            round(f.lat_deg * 1e7),
            round(f.lon_deg * 1e7),
            round((f.alt_m + self.spec.home_alt_amsl_m) * 1000),
            round(f.alt_m * 1000),
            _cm_s(vn),
            _cm_s(ve),
            _cm_s(vd),
            hdg,
        )

    def _extended_sys_state(self) -> MAVLinkMessage:
        return m.MAVLink_extended_sys_state_message(m.MAV_VTOL_STATE_UNDEFINED, self.flight.landed_state)

    def _battery_mv_ca(self) -> tuple[float, int, int]:
        pct = self.flight.battery_pct
        cell_mv = 3500 + 700 * pct / 100
        current = CURRENT_IN_AIR_CA if self.flight.in_air else CURRENT_ON_GROUND_CA
        return cell_mv, current, round(pct)

    def _sys_status(self) -> MAVLinkMessage:
        cell_mv, current_ca, pct = self._battery_mv_ca()
        return m.MAVLink_sys_status_message(
            _SENSORS, _SENSORS, _SENSORS, 200, round(cell_mv * CELLS), current_ca, pct, 0, 0, 0, 0, 0, 0
        )

    def _battery_status(self) -> MAVLinkMessage:
        cell_mv, current_ca, pct = self._battery_mv_ca()
        voltages = [round(cell_mv)] * CELLS + [0xFFFF] * (10 - CELLS)
        consumed_mah = round(CAPACITY_MAH * (100.0 - self.flight.battery_pct) / 100.0)
        return m.MAVLink_battery_status_message(
            0,
            m.MAV_BATTERY_FUNCTION_ALL,
            m.MAV_BATTERY_TYPE_LIPO,
            0x7FFF,
            voltages,
            current_ca,
            consumed_mah,
            -1,
            pct,
            round(self.spec.endurance_s * self.flight.battery_pct / 100.0),
        )

    def _send_mission_current(self) -> None:
        count = self.store.count(0)
        self._next_current_s = self._now_s + MISSION_CURRENT_INTERVAL_S
        mode = 1 if self.flight.flying else 2
        total = count if count else 0xFFFF
        self.send(m.MAVLink_mission_current_message(self.store.current_seq, total, self.flight.state(count), mode))

    def _repeat_reached(self) -> None:
        if self.flight.last_reached >= 0 and self._reached_repeats < REACHED_REPEATS and not self.flavour.home_at_seq0:
            self._reached_repeats += 1
            self.send(m.MAVLink_mission_item_reached_message(self.flight.last_reached))

    def _heartbeat(self) -> MAVLinkMessage:
        base_mode = m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | m.MAV_MODE_FLAG_STABILIZE_ENABLED
        if self.armed:
            base_mode |= m.MAV_MODE_FLAG_SAFETY_ARMED
        if self.flight.flying or self.flight.mode in (Mode.LAND, Mode.RTL):
            base_mode |= m.MAV_MODE_FLAG_AUTO_ENABLED | m.MAV_MODE_FLAG_GUIDED_ENABLED
        status = m.MAV_STATE_ACTIVE if self.armed else m.MAV_STATE_STANDBY
        return m.MAVLink_heartbeat_message(
            m.MAV_TYPE_QUADROTOR, self.flavour.autopilot, base_mode, self.custom_mode, status, 3
        )


def _cm_s(v_m_s: float) -> int:
    return max(-32767, min(32767, round(v_m_s * 100)))


def _describe(msg: MAVLinkMessage) -> str:
    kind = msg.get_type()
    if kind in ("COMMAND_LONG", "COMMAND_INT"):
        entry = m.enums["MAV_CMD"].get(msg.command)
        return f"{kind} {entry.name if entry is not None else msg.command}"
    if kind == "MISSION_COUNT":
        return f"MISSION_COUNT {msg.count} (type {msg.mission_type})"
    if hasattr(msg, "mission_type"):
        return f"{kind} (type {msg.mission_type})"
    return kind
