"""Validation of the vector inputs (sectors, no-fly zones, LKP, wind, fleet registrations) into frozen records.

Every parser takes the raw payload and either returns a record in WGS84 degrees or raises
:class:`ServiceError` with a code, a message that quotes what was received, and the offending field
(a dotted path into the GeoJSON, e.g. ``properties.entry`` or ``geometry.coordinates[0][3]``). Nothing is
stored unless parsing succeeded. Geometry checks run in a local metric frame around the input itself
(via :mod:`gcs.geo.geodetic`), with the planner's own validation (``planner.scenario.Sector``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from gcs.config.fleet import AUTOPILOTS, VehicleConfig, VehicleDefaults
from gcs.config.load import AppConfig
from gcs.config.scenario import LIMIT_FIELDS
from gcs.config.service import CaltopoConfig
from gcs.errors import ConfigError
from gcs.geo.frames import frame_near
from gcs.geo.geodetic import LocalFrame
from gcs.service.protocol import Code, ServiceError, loads_object
from gcs.service.times import parse_time
from planner.errors import InvalidScenarioError
from planner.flight import VehicleLimits
from planner.geometry import is_simple_polygon
from planner.scenario import Sector

LonLat = tuple[float, float]
SECTOR_STATUSES = ("DRAFT", "PREPARED", "INPROGRESS", "COMPLETED")


@dataclass(frozen=True, slots=True)
class IntakeRules:
    """What parsing an input needs from the configuration: DEM tile limits and the values of omitted keys.

    max_dem_pixels, default_datum: ``service.limits.max_dem_pixels`` and ``terrain.vertical_datum`` (DEM tiles).
    lanes_per_searcher: ``searchers.lanes_per_searcher``. vehicles: ``[fleet_defaults]`` and ``[uav]``'s limits.
    caltopo: ``[service.caltopo]``, the values of a CalTopo Assignment's missing project properties.
    tracks: the detection of a track and the sigma of a clue that set none (:class:`TrackDefaults`).
    """

    max_dem_pixels: int
    default_datum: str
    lanes_per_searcher: int
    vehicles: VehicleDefaults
    caltopo: CaltopoConfig
    tracks: TrackDefaults


@dataclass(frozen=True, slots=True)
class TrackDefaults:
    """``tracks``/``clues`` values of omitted keys: a searcher's detection (``[evaluation] searcher_radius_m``,
    ``searcher_p``), a UAV's camera (``[uav] camera_fov_deg``), a clue's ``sigma_m`` (``[service.tracks]``)."""

    searcher_radius_m: float
    searcher_p: float
    camera_fov_deg: float
    clue_sigma_m: float


def intake_rules(app: AppConfig) -> IntakeRules:
    """The rules of ``app``'s configuration."""
    return IntakeRules(
        app.service.limits.max_dem_pixels,
        app.scenario.terrain.vertical_datum,
        app.scenario.lanes_per_searcher,
        app.fleet_defaults,
        app.service.caltopo,
        TrackDefaults(
            app.evaluation.detection.searcher_radius_m,
            app.evaluation.detection.searcher_p,
            app.scenario.uav_team.camera_fov_deg,
            app.service.tracks.clue_sigma_m,
        ),
    )


@dataclass(frozen=True, slots=True)
class SectorInput:
    """A ground-team sector assignment. ``ring_lonlat`` has no closing vertex. COMPLETED sectors are kept
    (and shown in ``status``) but no longer planned around."""

    sector_id: str
    title: str
    status: str
    ring_lonlat: tuple[LonLat, ...]
    entry_lonlat: LonLat
    exit_lonlat: LonLat
    searcher_count: int
    searcher_speed_m_s: float
    lanes_per_searcher: int

    @property
    def active(self) -> bool:
        return self.status != "COMPLETED"

    def bounds_lonlat(self) -> tuple[float, float, float, float]:
        """``(west, south, east, north)`` degrees."""
        lon = [p[0] for p in self.ring_lonlat]
        lat = [p[1] for p in self.ring_lonlat]
        return (min(lon), min(lat), max(lon), max(lat))


@dataclass(frozen=True, slots=True)
class NoFlyInput:
    """A no-fly cylinder; polygons arrive as their enclosing circle (conservative)."""

    zone_id: str
    centre_lonlat: LonLat
    radius_m: float


@dataclass(frozen=True, slots=True)
class LkpInput:
    """Last known point, the subject category (selects lost-person statistics) and optionally the time
    from the LKP to the search start (``search_start_s``; the configured value otherwise). ``time_us``: when
    the person was last seen (microseconds since 1970-01-01 UTC, from ``time_utc``), ``None`` when not given:
    then the incident has no absolute time (no belief, no ``at_utc`` plans)."""

    lonlat: LonLat
    subject_category: str
    search_start_s: float | None
    time_us: int | None = None


@dataclass(frozen=True, slots=True)
class WindInput:
    """The wind over the incident: ``speed_m_s`` blowing from ``from_deg`` (degrees clockwise from north)."""

    speed_m_s: float
    from_deg: float


@dataclass(frozen=True, slots=True)
class FleetInput:
    """A vehicle registration: how to reach it, its flavour, and where it launches and recovers."""

    vehicle: VehicleConfig
    launch_lonlat: LonLat | None
    recovery_lonlat: LonLat | None


def _fail(code: str, message: str, field: str | None = None) -> ServiceError:
    return ServiceError(code, message, field)


def _number(value: Any, field: str, unit: str, check: Callable[[float], bool] | None = None, what: str = "") -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _fail(Code.INVALID_VALUE, f"must be a number in {unit}, got {value!r}", field)
    if not math.isfinite(value):
        raise _fail(Code.INVALID_VALUE, f"must be finite, got {value!r}", field)
    if check is not None and not check(float(value)):
        raise _fail(Code.INVALID_VALUE, f"must be {what} {unit}, got {value!r} {unit}", field)
    return float(value)


def _integer(value: Any, field: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise _fail(Code.INVALID_VALUE, f"must be an integer >= {minimum}, got {value!r}", field)
    return value


def _text(value: Any, field: str) -> str:
    if not isinstance(value, str):
        raise _fail(Code.INVALID_VALUE, f"must be a string, got {value!r}", field)
    return value


def lonlat(value: Any, field: str) -> LonLat:
    """A ``[lon, lat]`` (or ``[lon, lat, alt, ...]``) position, or a GeoJSON Point geometry, in range."""
    if isinstance(value, dict) and value.get("type") == "Point":
        return lonlat(value.get("coordinates"), f"{field}.coordinates")
    if not isinstance(value, list) or len(value) < 2:
        raise _fail(Code.INVALID_GEOJSON, f"must be a [lon, lat] position, got {value!r}", field)
    lon = _number(value[0], f"{field}[0]", "degrees")
    lat = _number(value[1], f"{field}[1]", "degrees")
    if not -180.0 <= lon <= 180.0:
        raise _fail(Code.INVALID_VALUE, f"longitude must be within [-180, 180] degrees, got {lon!r}", f"{field}[0]")
    if not -90.0 <= lat <= 90.0:
        raise _fail(Code.INVALID_VALUE, f"latitude must be within [-90, 90] degrees, got {lat!r}", f"{field}[1]")
    return (lon, lat)


def _feature(payload: bytes, what: str, geometry_types: tuple[str, ...]) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(geometry, properties)`` of a GeoJSON Feature whose geometry type is one of ``geometry_types``."""
    doc = loads_object(payload, what)
    if doc.get("type") != "Feature":
        raise _fail(Code.INVALID_GEOJSON, f"{what} must be a GeoJSON Feature, got type {doc.get('type')!r}", "type")
    geometry = doc.get("geometry")
    if not isinstance(geometry, dict):
        raise _fail(Code.INVALID_GEOJSON, f"{what} needs a geometry object, got {geometry!r}", "geometry")
    if geometry.get("type") not in geometry_types:
        raise _fail(
            Code.INVALID_GEOJSON,
            f"{what} geometry must be {' or '.join(geometry_types)}, got {geometry.get('type')!r}",
            "geometry.type",
        )
    properties = doc.get("properties")
    if properties is None:
        properties = {}
    if not isinstance(properties, dict):
        raise _fail(Code.INVALID_GEOJSON, f"properties must be an object, got {properties!r}", "properties")
    return geometry, properties


def polygon_ring(geometry: dict[str, Any]) -> tuple[LonLat, ...]:
    """The outer ring of a Polygon geometry without its closing vertex or repeated vertices."""
    rings = geometry.get("coordinates")
    field = "geometry.coordinates"
    if not isinstance(rings, list) or not rings or not isinstance(rings[0], list):
        raise _fail(Code.INVALID_GEOJSON, f"a Polygon needs a list of rings, got {rings!r}"[:200], field)
    if len(rings) > 1:
        raise _fail(Code.INVALID_GEOMETRY, f"polygons with holes are not supported ({len(rings) - 1} holes)", field)
    points = [lonlat(p, f"{field}[0][{i}]") for i, p in enumerate(rings[0])]
    ring = [p for i, p in enumerate(points) if i == 0 or p != points[i - 1]]
    if len(ring) > 1 and ring[0] == ring[-1]:
        ring = ring[:-1]
    if len(ring) < 3:
        raise _fail(Code.INVALID_GEOMETRY, f"a polygon needs at least 3 distinct vertices, got {len(ring)}", field)
    return tuple(ring)


def _local(ring: tuple[LonLat, ...]) -> tuple[LocalFrame, np.ndarray]:
    frame = frame_near(ring[0][0], ring[0][1])
    xy = frame.to_enu_m([p[0] for p in ring], [p[1] for p in ring])
    return frame, xy


_SECTOR_FIELDS = {
    "polygon_enu_m": "geometry.coordinates",
    "entry_enu_m": "properties.entry",
    "exit_enu_m": "properties.exit",
    "searcher_count": "properties.searcher_count",
    "searcher_speed_m_s": "properties.searcher_speed_m_s",
    "lanes_per_searcher": "properties.lanes_per_searcher",
}


def polygon_of(geometry: dict[str, Any], what: str) -> tuple[LonLat, ...]:
    """The ring of a Polygon, or of a MultiPolygon's largest part (by area in a local metric frame)."""
    if geometry["type"] == "Polygon":
        return polygon_ring(geometry)
    parts = geometry.get("coordinates")
    if not isinstance(parts, list) or not parts:
        raise _fail(Code.INVALID_GEOJSON, f"a MultiPolygon needs a list of polygons, got {parts!r}"[:200], "geometry")
    rings = []
    for i, part in enumerate(parts):
        try:
            rings.append(polygon_ring({"type": "Polygon", "coordinates": part}))
        except ServiceError as err:
            field = (err.field or "").replace("geometry.coordinates", f"geometry.coordinates[{i}]", 1)
            raise _fail(err.code, f"{what} MultiPolygon part {i}: {err.message}", field) from None
    frame = frame_near(rings[0][0][0], rings[0][0][1])
    areas = []
    for ring in rings:
        xy = frame.to_enu_m([p[0] for p in ring], [p[1] for p in ring])
        x, y = xy[:, 0], xy[:, 1]
        areas.append(abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))) / 2.0)
    return rings[int(np.argmax(areas))]


def _mm(offsets_m: np.ndarray) -> np.ndarray:
    """Lengths of ``(n, 2)`` offsets rounded to the millimetre (so near-ties go to the first vertex)."""
    return np.round(np.linalg.norm(offsets_m, axis=1), 3)


def derived_entry_exit(ring: tuple[LonLat, ...], toward: LonLat | None = None) -> tuple[LonLat, LonLat]:
    """Entry and exit of a sector that names neither (``docs/api.md``): the entry is the ring vertex nearest
    ``toward`` (the LKP, where one is known), else the vertex farthest from the vertices' mean; the exit is the
    vertex farthest from the entry. Distances in a local metric frame, to the millimetre; ties go to the first vertex in
    ring order."""
    frame, xy = _local(ring)
    if toward is not None:
        target = frame.to_enu_m([toward[0]], [toward[1]])[0]
        entry = int(np.argmin(_mm(xy - target)))
    else:
        entry = int(np.argmax(_mm(xy - xy.mean(axis=0))))
    exit_ = int(np.argmax(_mm(xy - xy[entry])))
    return ring[entry], ring[exit_]


def _entry_exit(props: dict[str, Any], ring: tuple[LonLat, ...]) -> tuple[LonLat, LonLat]:
    """``properties.entry``/``exit`` where given; a missing one by :func:`derived_entry_exit` (a missing exit: the
    vertex farthest from the given entry; a missing entry: the vertex farthest from the given exit)."""
    entry = lonlat(props["entry"], "properties.entry") if "entry" in props else None
    exit_ = lonlat(props["exit"], "properties.exit") if "exit" in props else None
    if entry is not None and exit_ is not None:
        return entry, exit_
    if entry is None and exit_ is None:
        return derived_entry_exit(ring)
    known = entry if entry is not None else exit_
    assert known is not None
    frame, xy = _local(ring)
    at = frame.to_enu_m([known[0]], [known[1]])[0]
    far = ring[int(np.argmax(_mm(xy - at)))]
    return (known, far) if entry is not None else (far, known)


def _team_size(props: dict[str, Any], default: int) -> int:
    """``searcher_count``, else CalTopo's ``teamSize`` (an integer, or a string of digits), else ``default``."""
    if "searcher_count" in props:
        return _integer(props["searcher_count"], "properties.searcher_count", 0)
    value = props.get("teamSize")
    if value is None or value == "":
        return default
    if isinstance(value, str) and value.strip().isdigit():
        return int(value.strip())
    if isinstance(value, float) and value.is_integer() and value >= 0:
        return int(value)
    return _integer(value, "properties.teamSize", 0)


def _searcher_speed(props: dict[str, Any], caltopo: CaltopoConfig) -> float:
    """``searcher_speed_m_s``, else the speed ``[service.caltopo]`` gives CalTopo's ``resourceType``."""
    if "searcher_speed_m_s" in props:
        return _number(props["searcher_speed_m_s"], "properties.searcher_speed_m_s", "m/s", lambda v: v > 0, ">")
    resource = props.get("resourceType")
    if resource is None or resource == "":
        return caltopo.default_speed_m_s
    speed = caltopo.speed_of(_text(resource, "properties.resourceType"))
    return caltopo.default_speed_m_s if speed is None else speed


def parse_sector(sector_id: str, payload: bytes, rules: IntakeRules) -> SectorInput:
    """A sector Feature: this project's properties, or a CalTopo/SARTopo Assignment as exported, whose missing
    properties ``rules.caltopo`` and :func:`derived_entry_exit` supply (see ``docs/api.md``) -> :class:`SectorInput`."""
    geometry, props = _feature(payload, "sector", ("Polygon", "MultiPolygon", "LineString", "MultiLineString"))
    if geometry["type"] in ("LineString", "MultiLineString"):
        raise _fail(
            Code.INVALID_GEOJSON,
            f"sector geometry must be Polygon or MultiPolygon, got {geometry['type']!r} (a line assignment has no "
            "area to plan around: draw it as a polygon)",
            "geometry.type",
        )
    ring = polygon_of(geometry, "sector")
    entry, exit_ = _entry_exit(props, ring)
    status = _text(props.get("status", "PREPARED"), "properties.status").upper()
    if status not in SECTOR_STATUSES:
        raise _fail(Code.INVALID_VALUE, f"must be one of {list(SECTOR_STATUSES)}, got {status!r}", "properties.status")
    title = props.get("title")
    record = SectorInput(
        sector_id=sector_id,
        title=_text(title if title not in (None, "") else sector_id, "properties.title"),
        status=status,
        ring_lonlat=ring,
        entry_lonlat=entry,
        exit_lonlat=exit_,
        searcher_count=_team_size(props, rules.caltopo.default_team_size),
        searcher_speed_m_s=_searcher_speed(props, rules.caltopo),
        lanes_per_searcher=_integer(
            props.get("lanes_per_searcher", rules.lanes_per_searcher), "properties.lanes_per_searcher", 1
        ),
    )
    frame, _ = _local(ring)
    sector_in_frame(record, frame)  # the planner's own checks: simple polygon, entry and exit inside
    return record


def sector_in_frame(record: SectorInput, frame: LocalFrame) -> Sector:
    """The planner's :class:`Sector` of ``record`` in ``frame``; planner validation errors name the GeoJSON field."""
    ring = frame.to_enu_m([p[0] for p in record.ring_lonlat], [p[1] for p in record.ring_lonlat])
    points = frame.to_enu_m(
        [record.entry_lonlat[0], record.exit_lonlat[0]], [record.entry_lonlat[1], record.exit_lonlat[1]]
    )
    try:
        return Sector(
            sector_id=record.sector_id,
            polygon_enu_m=ring,
            entry_enu_m=points[0],
            exit_enu_m=points[1],
            searcher_count=record.searcher_count,
            searcher_speed_m_s=record.searcher_speed_m_s,
            lanes_per_searcher=record.lanes_per_searcher,
        )
    except InvalidScenarioError as err:
        field = _SECTOR_FIELDS.get(err.field, err.field)
        message = str(err).split(": ", 1)[-1]
        raise _fail(Code.INVALID_GEOMETRY, message.replace(" m lies", " (local metres) lies"), field) from None


def parse_nofly(zone_id: str, payload: bytes) -> NoFlyInput:
    """A Point Feature with ``properties.radius_m``, or a Polygon Feature (its enclosing circle)."""
    geometry, props = _feature(payload, "no-fly zone", ("Point", "Polygon"))
    if geometry["type"] == "Point":
        centre = lonlat(geometry.get("coordinates"), "geometry.coordinates")
        if "radius_m" not in props:
            raise _fail(Code.INVALID_GEOJSON, "a Point no-fly zone needs properties.radius_m", "properties.radius_m")
        radius = _number(props["radius_m"], "properties.radius_m", "m", lambda v: v > 0, ">")
        return NoFlyInput(zone_id, centre, radius)
    ring = polygon_ring(geometry)
    frame, xy = _local(ring)
    if not is_simple_polygon(xy):
        raise _fail(Code.INVALID_GEOMETRY, f"no-fly polygon {zone_id!r} is self-intersecting", "geometry.coordinates")
    centre_xy = xy.mean(axis=0)
    radius = float(np.max(np.linalg.norm(xy - centre_xy, axis=1)))
    lon, lat = frame.to_wgs84_deg(centre_xy[None, :])[0]
    return NoFlyInput(zone_id, (float(lon), float(lat)), max(radius, 1.0))


def parse_lkp(payload: bytes) -> LkpInput:
    """A Point Feature; ``properties.subject_category`` (string), ``search_start_s``, ``time_utc`` and
    ``search_start_utc`` optional (see :func:`_search_start_s`)."""
    geometry, props = _feature(payload, "lkp", ("Point",))
    position = lonlat(geometry.get("coordinates"), "geometry.coordinates")
    subject = _text(props.get("subject_category", ""), "properties.subject_category")
    start = props.get("search_start_s")
    start_s = None if start is None else _number(start, "properties.search_start_s", "s", lambda v: v >= 0, ">=")
    time_us = None if props.get("time_utc") is None else parse_time(props["time_utc"], "properties.time_utc")
    return LkpInput(
        lonlat=position,
        subject_category=subject,
        search_start_s=_search_start_s(start_s, time_us, props.get("search_start_utc")),
        time_us=time_us,
    )


START_AGREE_S = 1.0  # how far search_start_s and search_start_utc may disagree (rounding of the seconds)


def _search_start_s(start_s: float | None, time_us: int | None, start_utc: Any) -> float | None:
    """``search_start_s``, or the time from ``time_utc`` to ``search_start_utc`` (which needs ``time_utc``
    and must not be before it); both given, they must agree within ``START_AGREE_S``."""
    if start_utc is None:
        return start_s
    field = "properties.search_start_utc"
    start_us = parse_time(start_utc, field)
    if time_us is None:
        raise _fail(Code.INVALID_VALUE, "needs properties.time_utc (when the person was last seen)", field)
    from_utc_s = (start_us - time_us) / 1e6
    if from_utc_s < 0:
        raise _fail(Code.INVALID_VALUE, f"is {-from_utc_s:g} s before properties.time_utc (the LKP)", field)
    if start_s is not None and abs(start_s - from_utc_s) > START_AGREE_S:
        raise _fail(
            Code.INVALID_VALUE,
            f"is {start_s:g} s but search_start_utc - time_utc is {from_utc_s:g} s: give one or make them agree",
            "properties.search_start_s",
        )
    return from_utc_s


_WIND_KEYS = ("speed_m_s", "from_deg")


def parse_wind(payload: bytes) -> WindInput:
    """A JSON object ``{"speed_m_s": number >= 0, "from_deg": number}``; both keys required, no others."""
    doc = loads_object(payload, "wind")
    unknown = sorted(set(doc) - set(_WIND_KEYS))
    if unknown:
        raise _fail(Code.INVALID_VALUE, f"unknown key (known: {list(_WIND_KEYS)})", unknown[0])
    for name in _WIND_KEYS:
        if name not in doc:
            raise _fail(Code.INVALID_VALUE, f"wind needs {name!r}", name)
    return WindInput(
        speed_m_s=_number(doc["speed_m_s"], "speed_m_s", "m/s", lambda v: v >= 0, ">="),
        from_deg=_number(doc["from_deg"], "from_deg", "degrees"),
    )


_FLEET_KEYS = {
    "connection_url", "system_id", "autopilot", "speed_m_s", "endurance_s", "launch", "recovery", *LIMIT_FIELDS,
}  # fmt: skip


def _limits(doc: dict[str, Any], defaults: VehicleLimits) -> VehicleLimits:
    """``defaults`` with the airframe limits ``doc`` sets (``planner.flight.VehicleLimits`` checks each)."""
    own = {k: _number(doc[k], k, "m" if k.endswith("_m") else "m/s") for k in LIMIT_FIELDS if k in doc}
    try:
        return replace(defaults, **own)
    except InvalidScenarioError as err:
        raise _fail(Code.INVALID_VALUE, str(err).split(": ", 1)[-1], err.field) from None


def limits_json(limits: VehicleLimits) -> dict[str, float]:
    """The airframe limits as a registration (and ``status``) names them."""
    return {k: float(getattr(limits, k)) for k in LIMIT_FIELDS}


def parse_fleet(uav_id: str, payload: bytes, defaults: VehicleDefaults) -> FleetInput:
    """A JSON object registering vehicle ``uav_id`` (see ``docs/api.md``)."""
    doc = loads_object(payload, "fleet registration")
    unknown = sorted(set(doc) - _FLEET_KEYS)
    if unknown:
        raise _fail(Code.INVALID_VALUE, f"unknown key (known: {sorted(_FLEET_KEYS)})", unknown[0])
    for name in ("connection_url", "system_id", "autopilot"):
        if name not in doc:
            raise _fail(Code.INVALID_VALUE, f"fleet registration needs {name!r}", name)
    autopilot = _text(doc["autopilot"], "autopilot")
    if autopilot not in AUTOPILOTS:
        raise _fail(Code.INVALID_VALUE, f"must be one of {list(AUTOPILOTS)}, got {autopilot!r}", "autopilot")
    try:
        vehicle = VehicleConfig(
            uav_id=uav_id,
            connection_url=_text(doc["connection_url"], "connection_url"),
            system_id=_integer(doc["system_id"], "system_id", 1),
            autopilot=autopilot,
            speed_m_s=_number(doc.get("speed_m_s", defaults.speed_m_s), "speed_m_s", "m/s", lambda v: v > 0, ">"),
            endurance_s=_number(doc.get("endurance_s", defaults.endurance_s), "endurance_s", "s", lambda v: v > 0, ">"),
            limits=_limits(doc, defaults.limits),
        )
    except ConfigError as err:
        raise _fail(Code.INVALID_VALUE, str(err).split(": ", 1)[-1], err.key.rsplit(".", 1)[-1]) from None
    launch = lonlat(doc["launch"], "launch") if doc.get("launch") is not None else None
    recovery = lonlat(doc["recovery"], "recovery") if doc.get("recovery") is not None else None
    return FleetInput(vehicle, launch, recovery)


def parse_vector_input(
    kind: str, item_id: str, payload: bytes, rules: IntakeRules
) -> SectorInput | NoFlyInput | LkpInput | WindInput | FleetInput:
    """Dispatch on the input kind of the key (``sectors``, ``nofly``, ``lkp``, ``wind`` or ``fleet``)."""
    if kind == "sectors":
        return parse_sector(item_id, payload, rules)
    if kind == "nofly":
        return parse_nofly(item_id, payload)
    if kind == "lkp":
        return parse_lkp(payload)
    if kind == "wind":
        return parse_wind(payload)
    if kind == "fleet":
        return parse_fleet(item_id, payload, rules.vehicles)
    raise ValueError(f"not a vector input kind: {kind!r}")
