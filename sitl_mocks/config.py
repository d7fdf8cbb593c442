"""The ``[mock_fleet]`` config table, parsed by the mocks themselves (stdlib only: no pymavlink is loaded).

Mock vehicles are not described twice: the caller hands over the raw ``[mock_fleet]`` mapping of the merged
configuration and the ``[[fleet]]`` vehicles as plain values (:class:`FleetVehicle`); :func:`parse_mock_fleet`
returns one ``(VehicleSpec, UdpLinkSpec)`` per fleet vehicle, with its system id, autopilot and connection,
the ``[mock_fleet]`` values and any ``[[mock_fleet.vehicles]]`` overrides (capacity, home, faults) for its
``uav_id``. Every top-level key must be present (the defaults live in ``config/default.toml`` only; an
override sets a subset). A bad value raises :class:`MockConfigError`, naming the dotted key, the value
received and the unit expected.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any
from urllib.parse import urlsplit

from sitl_mocks.spec import FaultSpec, UdpLinkSpec, VehicleSpec

TABLE = "mock_fleet"
ANY_HOSTS = ("", "0.0.0.0")
COUNTS = ("mission_capacity", "fence_capacity", "rally_capacity")  # items
HOME = (("home_lat_deg", "deg"), ("home_lon_deg", "deg"), ("home_alt_amsl_m", "m"))
FLIGHT = (
    ("climb_rate_m_s", "m/s"),
    ("descent_rate_m_s", "m/s"),
    ("rtl_alt_m", "m"),
    ("endurance_s", "s"),
    ("battery_pct", "%"),
)
FAULTS = tuple(f.name for f in fields(FaultSpec))
OVERRIDABLE = (*COUNTS, *(name for name, _ in (*HOME, *FLIGHT)))
# VehicleSpec fields that come from the [[fleet]] entry, by their name there
FROM_FLEET = {"system_id": "system_id", "flavour": "autopilot", "default_speed_m_s": "speed_m_s"}


class MockConfigError(ValueError):
    """A bad ``[mock_fleet]`` value, or a fleet vehicle a mock cannot serve.

    key: the dotted TOML path (``mock_fleet.vehicles[0].loss_to_vehicle``); detail: what is wrong with the
    value received, with the unit expected.
    """

    def __init__(self, key: str, detail: str) -> None:
        self.key = key
        self.detail = detail
        super().__init__(f"{key}: {detail}")


@dataclass(frozen=True, slots=True)
class FleetVehicle:
    """What a mock needs of one ``[[fleet]]`` vehicle (plain values; the GCS keeps its own type)."""

    uav_id: str
    system_id: int
    autopilot: str  # "px4" or "ardupilot"
    connection_url: str  # how the GCS reaches it: udpin://H:P (the mock sends to P) or udpout://H:P (it listens)
    speed_m_s: float  # flown until a DO_CHANGE_SPEED item sets another


@dataclass(frozen=True, slots=True)
class MockFleet:
    """``[mock_fleet]`` for one fleet: what :class:`sitl_mocks.runner.MockRunner` takes."""

    time_scale: float  # simulated flight seconds per wall-clock second
    vehicles: tuple[tuple[VehicleSpec, UdpLinkSpec], ...]

    def spec(self, uav_id: str) -> VehicleSpec:
        """The mock of the fleet vehicle ``uav_id``."""
        return next(spec for spec, _ in self.vehicles if spec.name == uav_id)


def parse_mock_fleet(table: Mapping[str, Any], fleet: Sequence[FleetVehicle], path: str = TABLE) -> MockFleet:
    """One mock per ``fleet`` vehicle from the ``[mock_fleet]`` mapping ``table`` (found at ``path``)."""
    top = _Table(table, path)
    top.check_known({"time_scale", "vehicles", *OVERRIDABLE})
    time_scale = top.number("time_scale", "(sim s per wall s)", positive=True)
    ids = {v.uav_id for v in fleet}
    overrides = {}
    for o in top.tables("vehicles", {"uav_id", *OVERRIDABLE, *FAULTS}):
        uav_id = o.text("uav_id")
        if uav_id not in ids:
            raise MockConfigError(o.key("uav_id"), f"names no [[fleet]] vehicle: {uav_id!r}")
        overrides[uav_id] = o
    vehicles = tuple((_spec(v, top, overrides.get(v.uav_id), time_scale), link_for(v)) for v in fleet)
    ports = [link.bind_port for _, link in vehicles if link.bind_port]
    if len(ports) != len(set(ports)):
        raise MockConfigError("fleet", f"mock vehicles reached by udpout:// need a port each, got {sorted(ports)}")
    return MockFleet(time_scale, vehicles)


def link_for(vehicle: FleetVehicle) -> UdpLinkSpec:
    """How the mock of ``vehicle`` must be reachable for the GCS's connection URL."""
    url = urlsplit(vehicle.connection_url)
    where = f"fleet[{vehicle.uav_id!r}].connection_url"
    try:
        port = url.port
    except ValueError:
        port = None
    if port is None or url.scheme not in ("udpin", "udp", "udpout"):
        raise MockConfigError(
            where, f"mock vehicles need a udpin:// or udpout:// URL with a port, got {vehicle.connection_url!r}"
        )
    host = url.hostname or ""
    if url.scheme == "udpout":
        return UdpLinkSpec(bind_host=host or "127.0.0.1", bind_port=port)
    return UdpLinkSpec(gcs_host="127.0.0.1" if host in ANY_HOSTS else host, gcs_port=port)


def _spec(v: FleetVehicle, top: _Table, override: _Table | None, time_scale: float) -> VehicleSpec:
    def source(name: str) -> _Table:  # the override table when it sets the key, else [mock_fleet]
        return override if override is not None and name in override.data else top

    values: dict[str, Any] = {name: source(name).integer(name, 0) for name in COUNTS}
    values.update({name: source(name).number(name, unit) for name, unit in (*HOME, *FLIGHT)})
    faults = _faults(override) if override is not None else FaultSpec()
    try:
        return VehicleSpec(
            v.system_id,
            v.autopilot,
            **values,
            default_speed_m_s=v.speed_m_s,
            time_scale=time_scale,
            name=v.uav_id,
            faults=faults,
        )
    except ValueError as err:  # "vehicle[<label>].<field>: <detail>"
        label = v.uav_id or f"sysid {v.system_id}"
        field, _, detail = str(err).removeprefix(f"vehicle[{label}].").partition(": ")
        key = f"fleet[{v.uav_id!r}].{FROM_FLEET[field]}" if field in FROM_FLEET else source(field).key(field)
        raise MockConfigError(key, detail) from None


def _faults(o: _Table) -> FaultSpec:
    values: dict[str, Any] = {}
    for f in fields(FaultSpec):
        if f.name not in o.data:
            continue
        if isinstance(f.default, bool):
            values[f.name] = o.flag(f.name)
        elif isinstance(f.default, int):
            values[f.name] = o.integer(f.name, -1)
        else:
            values[f.name] = o.number(f.name, "s" if f.name.endswith("_s") else "(probability)")
    try:
        return FaultSpec(**values)
    except ValueError as err:
        field, _, detail = str(err).partition(": ")
        raise MockConfigError(o.key(field.removeprefix("faults.")), detail) from None


class _Table:
    """Typed access to one TOML table, with its dotted path for the error messages."""

    def __init__(self, data: Mapping[str, Any], path: str) -> None:
        self.data = data
        self.path = path

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def raw(self, name: str) -> Any:
        if name not in self.data:
            raise MockConfigError(self.key(name), "missing")
        return self.data[name]

    def check_known(self, known: set[str]) -> None:
        unknown = sorted(set(self.data) - known)
        if unknown:
            raise MockConfigError(self.key(unknown[0]), f"unknown key (known: {sorted(known)})")

    def tables(self, name: str, known: set[str]) -> list[_Table]:
        value = self.raw(name)
        if not isinstance(value, list):
            raise MockConfigError(self.key(name), f"must be an array of tables, got {value!r}")
        tables = []
        for i, item in enumerate(value):
            path = f"{self.key(name)}[{i}]"
            if not isinstance(item, Mapping):
                raise MockConfigError(path, f"must be a table, got {item!r}")
            table = _Table(item, path)
            table.check_known(known)
            tables.append(table)
        return tables

    def number(self, name: str, unit: str, positive: bool = False) -> float:
        value = self.raw(name)
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise MockConfigError(self.key(name), f"must be a finite number in {unit}, got {value!r}")
        if positive and not value > 0:
            raise MockConfigError(self.key(name), f"must be > 0 {unit}, got {value!r} {unit}")
        return float(value)

    def integer(self, name: str, minimum: int) -> int:
        value = self.raw(name)
        if isinstance(value, bool) or not isinstance(value, int):
            raise MockConfigError(self.key(name), f"must be an integer, got {value!r}")
        if value < minimum:
            raise MockConfigError(self.key(name), f"must be >= {minimum}, got {value!r}")
        return value

    def text(self, name: str) -> str:
        value = self.raw(name)
        if not isinstance(value, str):
            raise MockConfigError(self.key(name), f"must be a string, got {value!r}")
        return value

    def flag(self, name: str) -> bool:
        value = self.raw(name)
        if not isinstance(value, bool):
            raise MockConfigError(self.key(name), f"must be true or false, got {value!r}")
        return value
