"""Vehicle registrations: which aircraft exist, how to reach them and what they are."""

from __future__ import annotations

from dataclasses import dataclass, field

from gcs.config.reader import TableReader, positive
from gcs.config.scenario import LIMIT_FIELDS, own_limits
from gcs.errors import ConfigError
from planner.flight import VehicleLimits

AUTOPILOTS = ("px4", "ardupilot")


@dataclass(frozen=True, slots=True)
class VehicleConfig:
    """One aircraft of the fleet.

    uav_id: the planner's name for it (plans refer to vehicles by ``uav_id`` only).
    connection_url: MAVSDK connection the vehicle is reached on (e.g. ``udpin://0.0.0.0:14540``); several
        vehicles may share one URL and are then told apart by ``system_id``.
    system_id: its MAVLink system id (1..254).
    autopilot: ``"px4"`` or ``"ardupilot"``: decides mission frames, home handling and quirks.
    speed_m_s, endurance_s: cruise airspeed and air time on a full battery (its sorties keep ``[uav]
        reserve_fraction`` of it in reserve).
    limits: what the airframe can do (turn radius, climb and descent rates, separation); ``[uav]``'s unless set.
    """

    uav_id: str
    connection_url: str
    system_id: int
    autopilot: str
    speed_m_s: float
    endurance_s: float
    limits: VehicleLimits = field(default_factory=VehicleLimits)

    def __post_init__(self) -> None:
        where = f"fleet[{self.uav_id!r}]"
        if not self.uav_id:
            raise ConfigError("fleet.uav_id", "must be a non-empty string")
        if self.autopilot not in AUTOPILOTS:
            raise ConfigError(f"{where}.autopilot", f"must be one of {list(AUTOPILOTS)}, got {self.autopilot!r}")
        if not 1 <= self.system_id <= 254:
            raise ConfigError(f"{where}.system_id", f"must be in 1..254, got {self.system_id}")
        if "://" not in self.connection_url:
            raise ConfigError(
                f"{where}.connection_url", f"must look like udpin://host:port, got {self.connection_url!r}"
            )
        if not self.speed_m_s > 0:
            raise ConfigError(f"{where}.speed_m_s", f"must be > 0 m/s, got {self.speed_m_s} m/s")
        if not self.endurance_s > 0:
            raise ConfigError(f"{where}.endurance_s", f"must be > 0 s, got {self.endurance_s} s")


@dataclass(frozen=True, slots=True)
class VehicleDefaults:
    """What a ``[[fleet]]`` entry or a Zenoh vehicle registration that omits a key gets: ``[fleet_defaults]``
    speed and endurance, and ``[uav]``'s airframe limits."""

    speed_m_s: float
    endurance_s: float
    limits: VehicleLimits = field(default_factory=VehicleLimits)


def parse_fleet_defaults(t: TableReader, limits: VehicleLimits) -> VehicleDefaults:
    return VehicleDefaults(
        speed_m_s=t.number("speed_m_s", "m/s", positive, "> 0"),
        endurance_s=t.number("endurance_s", "s", positive, "> 0"),
        limits=limits,
    )


_FLEET_FIELDS = {"uav_id", "connection_url", "system_id", "autopilot", "speed_m_s", "endurance_s", *LIMIT_FIELDS}


def parse_fleet(root: TableReader, defaults: VehicleDefaults) -> tuple[VehicleConfig, ...]:
    vehicles = []
    for v in root.tables("fleet", _FLEET_FIELDS):
        vehicles.append(
            VehicleConfig(
                uav_id=v.text("uav_id"),
                connection_url=v.text("connection_url"),
                system_id=v.integer("system_id", 1),
                autopilot=v.text("autopilot", AUTOPILOTS),
                speed_m_s=_optional(v, "speed_m_s", "m/s", defaults.speed_m_s),
                endurance_s=_optional(v, "endurance_s", "s", defaults.endurance_s),
                limits=own_limits(v, defaults.limits),
            )
        )
    ids = [v.uav_id for v in vehicles]
    if len(ids) != len(set(ids)):
        raise ConfigError("fleet", f"uav_id values must be unique, got {ids}")
    return tuple(vehicles)


def _optional(v: TableReader, name: str, unit: str, default: float) -> float:
    return v.number(name, unit, positive, "> 0") if name in v.data else default
