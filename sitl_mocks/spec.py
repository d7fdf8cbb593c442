"""What a mock vehicle is: its identity, flavour, limits, home, flight settings and injected faults.

Plain frozen dataclasses with validation and no pymavlink import, so configuration code can build them
cheaply. Every error names the field, the value received and the unit expected.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

FLAVOURS = ("px4", "ardupilot")
NO_FAULT = -1  # value of the optional integer fault fields when the fault is off


def _check(ok: bool, where: str, message: str) -> None:
    if not ok:
        raise ValueError(f"{where}: {message}")


def _probability(value: float, where: str) -> None:
    _check(0.0 <= value <= 1.0, where, f"must be a probability in [0, 1], got {value!r}")


@dataclass(frozen=True, slots=True)
class FaultSpec:
    """Faults injected on one vehicle's link and mission protocol (all off by default).

    seed: seed of the link's random draws (loss, duplication, reordering); the same seed and the same
        traffic give the same draws.
    loss_to_vehicle / loss_from_vehicle: probability that a datagram is dropped, per direction.
    latency_s: one-way delay added to every datagram, both directions.
    duplicate_prob: probability that a datagram is delivered twice (both directions).
    reorder_prob: probability that a datagram is held back by ``reorder_delay_s`` so later ones overtake it.
    nack_count_result: MAV_MISSION_RESULT answered to every MISSION_COUNT of ``nack_mission_type``.
    nack_item_seq / nack_item_result: the item seq answered with that MAV_MISSION_RESULT (transfer aborted).
    drop_final_acks: the first this many MISSION_ACK(ACCEPTED) that end an upload are not sent (the
        plan is stored; the GCS never hears so), the packet a lossy link most often costs.
    silent_after_items: the vehicle stops transmitting (and listening) once it has received this many
        mission items in total, like a radio that died mid-upload.
    blackout_after_items / blackout_s: once the vehicle has received this many mission items in total,
        the link drops every datagram, both ways, for ``blackout_s`` seconds (a fade behind a ridge),
        then works again; the vehicle itself keeps running its own timers meanwhile.
    deny_second_uploader: answer MISSION_DENIED to any other partner during a transfer (ArduPilot does
        this anyway; PX4 answers ERROR).
    mission_int_capability: whether AUTOPILOT_VERSION advertises MAV_PROTOCOL_CAPABILITY_MISSION_INT.
    """

    seed: int = 0
    loss_to_vehicle: float = 0.0
    loss_from_vehicle: float = 0.0
    latency_s: float = 0.0
    duplicate_prob: float = 0.0
    reorder_prob: float = 0.0
    reorder_delay_s: float = 0.05
    nack_count_result: int = NO_FAULT
    nack_item_seq: int = NO_FAULT
    nack_item_result: int = 1
    nack_mission_type: int = 0
    drop_final_acks: int = 0
    silent_after_items: int = NO_FAULT
    blackout_after_items: int = NO_FAULT
    blackout_s: float = 0.0
    deny_second_uploader: bool = False
    mission_int_capability: bool = True

    def __post_init__(self) -> None:
        for name in ("loss_to_vehicle", "loss_from_vehicle", "duplicate_prob", "reorder_prob"):
            _probability(getattr(self, name), f"faults.{name}")
        for name in ("latency_s", "reorder_delay_s", "blackout_s"):
            value = getattr(self, name)
            _check(math.isfinite(value) and value >= 0, f"faults.{name}", f"must be >= 0 s, got {value!r} s")
        for name in ("nack_count_result", "nack_item_seq", "silent_after_items", "blackout_after_items"):
            value = getattr(self, name)
            _check(value >= NO_FAULT, f"faults.{name}", f"must be >= 0 (or {NO_FAULT} = off), got {value!r}")
        _check(self.drop_final_acks >= 0, "faults.drop_final_acks", f"must be >= 0, got {self.drop_final_acks!r}")
        _check(0 <= self.nack_item_result <= 15, "faults.nack_item_result", "must be a MAV_MISSION_RESULT 0..15")
        _check(-1 <= self.nack_count_result <= 15, "faults.nack_count_result", "must be a MAV_MISSION_RESULT 0..15")
        _check(self.nack_mission_type in (0, 1, 2), "faults.nack_mission_type", "must be 0, 1 or 2")

    def describe(self) -> str:
        """The faults that are on, as ``name=value`` pairs ("none" when all are off)."""
        default = FaultSpec()
        on = [
            f"{f.name}={getattr(self, f.name)!r}"
            for f in fields(self)
            if getattr(self, f.name) != getattr(default, f.name)
        ]
        return ", ".join(on) if on else "none"

    @property
    def lossy(self) -> bool:
        """Whether the link itself misbehaves (as opposed to the protocol faults)."""
        return any(
            (self.loss_to_vehicle, self.loss_from_vehicle, self.latency_s, self.duplicate_prob, self.reorder_prob)
        )


@dataclass(frozen=True, slots=True)
class VehicleSpec:
    """One mock autopilot.

    system_id / component_id: its MAVLink address. flavour: ``"px4"`` or ``"ardupilot"``.
    mission_capacity / fence_capacity / rally_capacity: the most items of each type it stores (a larger
        MISSION_COUNT is answered NO_SPACE). For ArduPilot the mission capacity includes home at seq 0.
    home_*: where it stands (ArduPilot reports this as mission item 0).
    default_speed_m_s: speed flown until a DO_CHANGE_SPEED item sets another.
    time_scale: simulated flight seconds per wall-clock second (protocol timers always run in real time).
    climb_rate_m_s / descent_rate_m_s: vertical speeds of the flight model (PX4 MPC_Z_VEL_MAX_UP 3 m/s,
        ArduCopter WPNAV_SPEED_UP 2.5 m/s; descents, landing included, at the descent rate).
    rtl_alt_m: return altitude above home: RTL climbs to it first when lower (PX4 RTL_RETURN_ALT,
        ArduCopter RTL_ALT).
    endurance_s: air time from a full battery to empty; the charge falls linearly with air time.
    battery_pct: charge at start (percent).
    name: label used in logs and events (e.g. the uav_id).
    """

    system_id: int
    flavour: str
    component_id: int = 1
    mission_capacity: int = 1000
    fence_capacity: int = 64
    rally_capacity: int = 32
    home_lat_deg: float = 37.1962
    home_lon_deg: float = -80.5780
    home_alt_amsl_m: float = 600.0
    default_speed_m_s: float = 8.0
    time_scale: float = 1.0
    climb_rate_m_s: float = 3.0
    descent_rate_m_s: float = 1.5
    rtl_alt_m: float = 30.0
    endurance_s: float = 1200.0
    battery_pct: float = 100.0
    heartbeat_interval_s: float = 1.0
    name: str = ""
    faults: FaultSpec = field(default_factory=FaultSpec)

    def __post_init__(self) -> None:
        where = f"vehicle[{self.label}]"
        _check(1 <= self.system_id <= 254, f"{where}.system_id", f"must be in 1..254, got {self.system_id!r}")
        _check(self.flavour in FLAVOURS, f"{where}.flavour", f"must be one of {list(FLAVOURS)}, got {self.flavour!r}")
        for name in ("mission_capacity", "fence_capacity", "rally_capacity"):
            value = getattr(self, name)
            _check(0 <= value <= 65535, f"{where}.{name}", f"must be in 0..65535 items, got {value!r}")
        _check(
            -90 <= self.home_lat_deg <= 90,
            f"{where}.home_lat_deg",
            f"must be in [-90, 90] deg, got {self.home_lat_deg!r}",
        )
        _check(
            -180 <= self.home_lon_deg <= 180,
            f"{where}.home_lon_deg",
            f"must be in [-180, 180] deg, got {self.home_lon_deg!r}",
        )
        _check(
            math.isfinite(self.battery_pct) and 0 <= self.battery_pct <= 100,
            f"{where}.battery_pct",
            f"must be in [0, 100] %, got {self.battery_pct!r}",
        )
        _check(
            math.isfinite(self.rtl_alt_m) and self.rtl_alt_m >= 0,
            f"{where}.rtl_alt_m",
            f"must be >= 0 m, got {self.rtl_alt_m!r}",
        )
        for name in (
            "default_speed_m_s",
            "time_scale",
            "heartbeat_interval_s",
            "climb_rate_m_s",
            "descent_rate_m_s",
            "endurance_s",
        ):
            value = getattr(self, name)
            _check(math.isfinite(value) and value > 0, f"{where}.{name}", f"must be > 0, got {value!r}")

    @property
    def label(self) -> str:
        return self.name or f"sysid {self.system_id}"


@dataclass(frozen=True, slots=True)
class UdpLinkSpec:
    """Where a mock listens and whom it talks to.

    bind_host / bind_port: its own UDP socket (port 0 = any free port).
    gcs_host / gcs_port: where it sends until a GCS datagram arrives (then it answers the sender), as
        PX4 SITL does towards QGroundControl's 14550. Leave gcs_port at 0 when the GCS connects to the
        mock (``udpout://`` on the GCS side).
    """

    bind_host: str = "127.0.0.1"
    bind_port: int = 0
    gcs_host: str = "127.0.0.1"
    gcs_port: int = 0

    def __post_init__(self) -> None:
        for name in ("bind_port", "gcs_port"):
            value = getattr(self, name)
            _check(0 <= value <= 65535, f"link.{name}", f"must be a UDP port 0..65535, got {value!r}")
