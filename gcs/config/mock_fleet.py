"""The ``[mock_fleet]`` config table (``sar-gcs mock-fleet``).

Mock vehicles are not described twice: ``sar-gcs mock-fleet`` starts one per ``[[fleet]]`` vehicle
(same system id, autopilot and connection), with the ``[mock_fleet]`` defaults and any
``[[mock_fleet.vehicles]]`` overrides (capacity, home, faults) for that ``uav_id``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

from gcs.config.fleet import VehicleConfig
from gcs.config.reader import TableReader
from gcs.errors import ConfigError
from sitl_mocks.spec import FaultSpec

_MOCK_FIELDS = (
    "mission_capacity",
    "fence_capacity",
    "rally_capacity",
    "home_lat_deg",
    "home_lon_deg",
    "home_alt_amsl_m",
)
_FAULT_FIELDS = tuple(f.name for f in fields(FaultSpec))


@dataclass(frozen=True, slots=True)
class MockVehicleConfig:
    """One mock autopilot for one ``[[fleet]]`` vehicle (see ``config/default.toml``)."""

    uav_id: str
    mission_capacity: int
    fence_capacity: int
    rally_capacity: int
    home_lat_deg: float
    home_lon_deg: float
    home_alt_amsl_m: float
    faults: FaultSpec


@dataclass(frozen=True, slots=True)
class MockFleetConfig:
    time_scale: float
    vehicles: tuple[MockVehicleConfig, ...] = ()


def parse_mock_fleet(t: TableReader, fleet: Sequence[VehicleConfig]) -> MockFleetConfig:
    time_scale = t.number("time_scale", "(sim s per wall s)", lambda x: x > 0, "> 0")
    overrides = {}
    for o in t.tables("vehicles", {"uav_id", *_MOCK_FIELDS, *_FAULT_FIELDS}):
        uav_id = o.text("uav_id")
        if uav_id not in {v.uav_id for v in fleet}:
            raise ConfigError(o.key("uav_id"), f"names no [[fleet]] vehicle: {uav_id!r}")
        overrides[uav_id] = o
    return MockFleetConfig(time_scale, tuple(_mock_vehicle(v.uav_id, overrides.get(v.uav_id), t) for v in fleet))


def _mock_vehicle(uav_id: str, o: TableReader | None, t: TableReader) -> MockVehicleConfig:
    def source(name: str) -> TableReader:  # the override table when it sets the key, else [mock_fleet]
        return o if o is not None and name in o.data else t

    def count(name: str) -> int:
        return source(name).integer(name, 0)

    def number(name: str, unit: str) -> float:
        return source(name).number(name, unit)

    return MockVehicleConfig(
        uav_id=uav_id,
        mission_capacity=count("mission_capacity"),
        fence_capacity=count("fence_capacity"),
        rally_capacity=count("rally_capacity"),
        home_lat_deg=number("home_lat_deg", "deg"),
        home_lon_deg=number("home_lon_deg", "deg"),
        home_alt_amsl_m=number("home_alt_amsl_m", "m"),
        faults=_faults(o) if o is not None else FaultSpec(),
    )


def _faults(o: TableReader) -> FaultSpec:
    values: dict[str, Any] = {}
    for f in fields(FaultSpec):
        if f.name not in o.data:
            continue
        if f.type == "bool":
            values[f.name] = o.flag(f.name)
        elif f.type == "int":
            values[f.name] = o.integer(f.name, -1)
        else:
            values[f.name] = o.number(f.name, "s" if f.name.endswith("_s") else "(probability)")
    try:
        return FaultSpec(**values)
    except ValueError as err:
        field, _, message = str(err).partition(": ")
        raise ConfigError(o.key(field.removeprefix("faults.")), message) from None
