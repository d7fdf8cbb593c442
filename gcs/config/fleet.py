"""Vehicle registrations: which aircraft exist, how to reach them and what they are."""

from __future__ import annotations

from dataclasses import dataclass

from gcs.config.reader import TableReader, positive
from gcs.errors import ConfigError

AUTOPILOTS = ("px4", "ardupilot")


@dataclass(frozen=True, slots=True)
class VehicleConfig:
    """One aircraft of the fleet.

    uav_id: the planner's name for it (plans refer to vehicles by ``uav_id`` only).
    connection_url: MAVSDK connection the vehicle is reached on (e.g. ``udpin://0.0.0.0:14540``); several
        vehicles may share one URL and are then told apart by ``system_id``.
    system_id: its MAVLink system id (1..254).
    autopilot: ``"px4"`` or ``"ardupilot"``: decides mission frames, home handling and quirks.
    speed_m_s, endurance_s: cruise speed and usable flight time (for budgets).
    """

    uav_id: str
    connection_url: str
    system_id: int
    autopilot: str
    speed_m_s: float = 8.0
    endurance_s: float = 1200.0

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


_FLEET_FIELDS = {"uav_id", "connection_url", "system_id", "autopilot", "speed_m_s", "endurance_s"}


def parse_fleet(root: TableReader) -> tuple[VehicleConfig, ...]:
    vehicles = []
    for v in root.tables("fleet", _FLEET_FIELDS):
        vehicles.append(
            VehicleConfig(
                uav_id=v.text("uav_id"),
                connection_url=v.text("connection_url"),
                system_id=v.integer("system_id", 1),
                autopilot=v.text("autopilot", ("px4", "ardupilot")),
                speed_m_s=v.number("speed_m_s", "m/s", positive, "> 0") if "speed_m_s" in v.data else 8.0,
                endurance_s=v.number("endurance_s", "s", positive, "> 0") if "endurance_s" in v.data else 1200.0,
            )
        )
    ids = [v.uav_id for v in vehicles]
    if len(ids) != len(set(ids)):
        raise ConfigError("fleet", f"uav_id values must be unique, got {ids}")
    return tuple(vehicles)
