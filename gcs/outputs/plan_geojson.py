"""``plan.geojson``: the documented plan exchange format (see ``docs/plan-format.md``), read and written.

A GeoJSON FeatureCollection in WGS84. Features carry ``properties.kind``: ``uav_path`` (LineString of
``[lon, lat, alt_amsl_m]`` with ``uav_id``, ``times_s``, ``alt_agl_m``, ``length_m``, ``speed_m_s``, the
exact curve as ``control_points_enu_agl_m``, and its sortie: ``launch``, ``recovery``, ``launch_delay_s``,
``sortie_time_s``, ``endurance_s``, ``reserve_s``, ``limits``),
``searcher_path`` (LineString ``[lon, lat]`` with ``searcher_id``, ``sector_id``, ``times_s``), ``sector``
(Polygon with ``sector_id``, ``entry``, ``exit``), ``no_fly`` (Point with ``zone_id``, ``radius_m``) and
``lkp`` (Point). Top-level ``properties``: ``format``, ``scenario``, ``risk``, ``risk_pct_of_no_uav``,
``planning_time_s``, ``seed``, ``origin_lat_deg``, ``origin_lon_deg``, ``search_start_s``,
``vertical_datum``, ``wind``, ``method``, ``stopped_early``, ``risk_kind``. Times are seconds since the search
start; a UAV's follow its airspeed in the wind and its climb limits, from its launch (``UavPath.timed_track``).
Readers accept files written before the sortie keys and ``wind`` existed (those values are then ``None``).

:func:`plan_document` builds the document of a finished plan (anything shaped like
``gcs.planning.types.PlanOutcome``: :class:`FinishedPlan`), after planning; :func:`plan_geojson` is the
layer below it, from a scenario, paths, searcher tracks and top-level properties.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from gcs.errors import GcsError
from gcs.geo.geodetic import LocalFrame
from planner.errors import InvalidScenarioError
from planner.flight import VehicleLimits, Wind
from planner.plan import PlanResult, UavPath
from planner.safety import PathCheck
from planner.scenario import Scenario
from planner.searcher import SearcherTrack
from planner.world import WorldModel

FloatArray = NDArray[np.float64]
PLAN_FORMAT = "sar-gcs.plan.v1"
UAV_SAMPLE_SPACING_M = 5.0
LIMIT_KEYS = ("min_turn_radius_m", "max_climb_m_s", "max_descent_m_s", "min_separation_m", "min_vertical_separation_m")


class PlanFormatError(GcsError, ValueError):
    """A ``plan.geojson`` document is malformed; the message names the feature and field."""


@dataclass(frozen=True, slots=True)
class UavPathRecord:
    """One ``uav_path`` feature, decoded: ``(n,)`` arrays per vertex, and its sortie. The sortie's values are
    ``None`` in files written before they existed (and ``endurance_s``, ``reserve_s`` for unlimited endurance;
    ``sortie_time_s`` where the wind allows no headway); ``launch_delay_s`` is then 0."""

    uav_id: str
    lon_deg: FloatArray
    lat_deg: FloatArray
    alt_amsl_m: FloatArray
    alt_agl_m: FloatArray
    times_s: FloatArray
    length_m: float
    speed_m_s: float
    launch_lonlat: tuple[float, float] | None = None
    recovery_lonlat: tuple[float, float] | None = None
    launch_delay_s: float = 0.0
    sortie_time_s: float | None = None
    endurance_s: float | None = None
    reserve_s: float | None = None
    limits: VehicleLimits | None = None


@dataclass(frozen=True, slots=True)
class PlanDocument:
    """A decoded plan: its top-level properties, its UAV paths and the raw GeoJSON; ``wind`` is ``None`` in
    files written before plans carried it."""

    properties: dict[str, Any]
    uav_paths: tuple[UavPathRecord, ...]
    geojson: dict[str, Any]
    wind: Wind | None = None

    def uav(self, uav_id: str) -> UavPathRecord:
        for path in self.uav_paths:
            if path.uav_id == uav_id:
                return path
        raise PlanFormatError(f"plan has no uav_path for uav_id {uav_id!r}")


def _feature(geometry: dict[str, Any], properties: dict[str, Any]) -> dict[str, Any]:
    return {"type": "Feature", "geometry": geometry, "properties": properties}


def _lonlat(frame: LocalFrame, points_enu_m: FloatArray) -> list[list[float]]:
    return [[round(float(lon), 8), round(float(lat), 8)] for lon, lat in frame.to_wgs84_deg(points_enu_m)]


def _finite(value: float, digits: int = 3) -> float | None:
    return round(float(value), digits) if math.isfinite(value) else None


def uav_path_feature(
    path: UavPath, scenario: Scenario, frame: LocalFrame, check: PathCheck | None = None
) -> dict[str, Any]:
    """The ``uav_path`` feature of ``path``: vertices every ~5 m of the flown curve, timed in the wind from its
    launch, and its sortie (``check``'s air time when given, else the path's own timing)."""
    track = path.timed_track(scenario.terrain, spacing_m=UAV_SAMPLE_SPACING_M)
    alt_amsl = scenario.terrain.elevation_at(track.positions_enu_m) + track.alt_agl_m
    coords = [
        [lon, lat, round(float(z), 3)]
        for (lon, lat), z in zip(_lonlat(frame, track.positions_enu_m), alt_amsl, strict=True)
    ]
    sortie_s = check.sortie_time_s if check is not None else path.timing(scenario.terrain)[1].sortie_s
    spec = next((u for u in scenario.uav_team.uavs if u.uav_id == path.uav_id), None)
    return _feature(
        {"type": "LineString", "coordinates": coords},
        {
            "kind": "uav_path",
            "uav_id": path.uav_id,
            "times_s": [round(float(t), 3) for t in track.times_s],
            "alt_agl_m": [round(float(a), 3) for a in track.alt_agl_m],
            "length_m": round(path.length_m(scenario.terrain), 3),
            "speed_m_s": path.speed_m_s,
            "control_points_enu_agl_m": [[round(float(v), 4) for v in row] for row in path.control_points_m],
            "launch": coords[0][:2],
            "recovery": coords[-1][:2],
            "launch_delay_s": round(float(path.launch_delay_s), 3),
            "sortie_time_s": _finite(sortie_s),
            "endurance_s": _finite(spec.endurance_s) if spec is not None else None,
            "reserve_s": _finite(spec.reserve_s) if spec is not None else None,
            "limits": {k: float(getattr(path.limits, k)) for k in LIMIT_KEYS},
        },
    )


def searcher_feature(track: SearcherTrack, frame: LocalFrame, every_s: float = 10.0) -> dict[str, Any]:
    step = (
        max(1, int(round(every_s / max(float(np.median(np.diff(track.times_s))), 1e-9))))
        if len(track.times_s) > 1
        else 1
    )
    idx = np.unique(np.concatenate([np.arange(0, len(track.times_s), step), [len(track.times_s) - 1]]))
    return _feature(
        {"type": "LineString", "coordinates": _lonlat(frame, track.positions_enu_m[idx])},
        {
            "kind": "searcher_path",
            "searcher_id": track.searcher_id,
            "sector_id": track.sector_id,
            "times_s": [round(float(t), 3) for t in track.times_s[idx]],
            "completed": track.completed,
        },
    )


def scenario_features(scenario: Scenario, frame: LocalFrame) -> list[dict[str, Any]]:
    """``sector``, ``no_fly`` and ``lkp`` features."""
    features = []
    for s in scenario.sectors:
        ring = _lonlat(frame, np.vstack([s.polygon_enu_m, s.polygon_enu_m[:1]]))
        features.append(
            _feature(
                {"type": "Polygon", "coordinates": [ring]},
                {
                    "kind": "sector",
                    "sector_id": s.sector_id,
                    "entry": _lonlat(frame, s.entry_enu_m[None, :])[0],
                    "exit": _lonlat(frame, s.exit_enu_m[None, :])[0],
                    "searcher_count": s.searcher_count,
                    "searcher_speed_m_s": s.searcher_speed_m_s,
                },
            )
        )
    for z in scenario.no_fly_zones:
        point = _lonlat(frame, z.centre_enu_m[None, :])[0]
        features.append(
            _feature(
                {"type": "Point", "coordinates": point},
                {"kind": "no_fly", "zone_id": z.zone_id, "radius_m": z.radius_m},
            )
        )
    lkp = _lonlat(frame, scenario.lkp_enu_m[None, :])[0]
    features.append(_feature({"type": "Point", "coordinates": lkp}, {"kind": "lkp"}))
    return features


def plan_geojson(
    scenario: Scenario,
    uav_paths: list[UavPath],
    searcher_tracks: tuple[SearcherTrack, ...] | list[SearcherTrack],
    properties: dict[str, Any],
    checks: tuple[PathCheck, ...] | list[PathCheck] = (),
) -> dict[str, Any]:
    """The whole ``plan.geojson`` document. ``properties`` adds to the required top-level keys; ``checks``
    (the plan's exact path checks) give each path's sortie time."""
    frame = LocalFrame(scenario.origin)
    by_uav = {c.uav_id: c for c in checks}
    features = [uav_path_feature(p, scenario, frame, by_uav.get(p.uav_id)) for p in uav_paths]
    features += [searcher_feature(t, frame) for t in searcher_tracks]
    features += scenario_features(scenario, frame)
    top = {
        "format": PLAN_FORMAT,
        "scenario": scenario.name,
        "origin_lat_deg": scenario.origin.lat_deg,
        "origin_lon_deg": scenario.origin.lon_deg,
        "search_start_s": scenario.timing.search_start_s,
        "vertical_datum": scenario.terrain.vertical_datum,
        "wind": {"speed_m_s": scenario.wind.speed_m_s, "from_deg": scenario.wind.from_deg},
    }
    top.update(properties)
    return {"type": "FeatureCollection", "properties": top, "features": features}


class FinishedPlan(Protocol):
    """What a plan's document is made from; ``gcs.planning.types.PlanOutcome`` is one (``gcs.outputs`` never
    imports ``gcs.planning``)."""

    @property
    def result(self) -> PlanResult: ...

    @property
    def world(self) -> WorldModel: ...

    @property
    def seed(self) -> int: ...

    @property
    def risk_kind(self) -> str: ...

    @property
    def planning_time_s(self) -> float: ...


def plan_document(plan: FinishedPlan) -> dict[str, Any]:
    """The ``plan.geojson`` document of a finished plan: the world's scenario (the planned UAVs only), the
    result's UAV paths, the world's searcher tracks, and the plan's numbers as top-level properties."""
    r = plan.result
    props = {
        "risk": r.risk,
        "risk_pct_of_no_uav": r.risk_pct_of_no_uav,
        "planning_time_s": plan.planning_time_s,
        "seed": plan.seed,
        "method": r.method,
        "stopped_early": r.stopped_early,
        "risk_kind": plan.risk_kind,
    }
    return plan_geojson(plan.world.scenario, list(r.uav_paths), plan.world.searcher_tracks, props, r.checks)


def write_plan(path: Path, document: dict[str, Any]) -> None:
    """Write atomically (temporary file, then rename), so readers never see half a plan."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(document, allow_nan=False) + "\n")
    tmp.replace(path)


def read_plan(source: Path | str | dict[str, Any]) -> PlanDocument:
    """Decode and validate a plan from a file path, JSON text or an already parsed mapping."""
    if isinstance(source, dict):
        doc = source
    else:
        text = (
            Path(source).read_text()
            if isinstance(source, Path) or not str(source).lstrip().startswith("{")
            else str(source)
        )
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as err:
            raise PlanFormatError(f"plan is not valid JSON: {err}") from None
    if not isinstance(doc, dict) or doc.get("type") != "FeatureCollection":
        raise PlanFormatError("plan must be a GeoJSON FeatureCollection")
    features = doc.get("features")
    if not isinstance(features, list):
        raise PlanFormatError("plan.features must be a list")
    paths = [_uav_record(i, f) for i, f in enumerate(features) if _kind(f) == "uav_path"]
    ids = [p.uav_id for p in paths]
    if len(ids) != len(set(ids)):
        raise PlanFormatError(f"plan has duplicate uav_id values: {ids}")
    properties = dict(doc.get("properties") or {})
    return PlanDocument(properties, tuple(paths), doc, _wind(properties.get("wind")))


def _wind(value: Any) -> Wind | None:
    if value is None:
        return None
    if not isinstance(value, dict) or set(value) != {"speed_m_s", "from_deg"}:
        raise PlanFormatError(f"properties.wind must be {{'speed_m_s', 'from_deg'}}, got {value!r}")
    speed, from_deg = value["speed_m_s"], value["from_deg"]
    for name, v in (("speed_m_s", speed), ("from_deg", from_deg)):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise PlanFormatError(f"properties.wind.{name} must be a finite number, got {v!r}")
    if speed < 0:
        raise PlanFormatError(f"properties.wind.speed_m_s must be >= 0 m/s, got {speed!r}")
    return Wind(float(speed), float(from_deg))


def _kind(feature: Any) -> str | None:
    if not isinstance(feature, dict) or not isinstance(feature.get("properties"), dict):
        return None
    kind = feature["properties"].get("kind")
    return kind if isinstance(kind, str) else None


def _uav_record(index: int, feature: dict[str, Any]) -> UavPathRecord:
    props = feature["properties"]
    uav_id = props.get("uav_id")
    where = f"features[{index}] (uav_id {uav_id!r})"
    if not isinstance(uav_id, str) or not uav_id:
        raise PlanFormatError(f"features[{index}]: uav_path needs a non-empty string uav_id")
    geom = feature.get("geometry") or {}
    if geom.get("type") != "LineString":
        raise PlanFormatError(f"{where}: geometry must be a LineString, got {geom.get('type')!r}")
    coords = _numbers(geom.get("coordinates"), where, "coordinates", width=3)
    n = len(coords)
    if n < 2:
        raise PlanFormatError(f"{where}: a path needs at least 2 vertices, got {n}")
    lon, lat, alt = coords[:, 0], coords[:, 1], coords[:, 2]
    if np.any(np.abs(lat) > 90) or np.any(np.abs(lon) > 180):
        raise PlanFormatError(f"{where}: coordinates out of range (lon within +-180, lat within +-90 degrees)")
    times = _numbers(props.get("times_s"), where, "times_s", length=n)
    agl = _numbers(props.get("alt_agl_m"), where, "alt_agl_m", length=n)
    if np.any(np.diff(times) < 0):
        raise PlanFormatError(f"{where}: times_s must not decrease")
    speed = props.get("speed_m_s", 0.0)
    length = props.get("length_m", 0.0)
    for name, value in (("speed_m_s", speed), ("length_m", length)):
        if not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
            raise PlanFormatError(f"{where}: {name} must be a finite number >= 0, got {value!r}")
    sortie = {k: _optional_seconds(props, k, where) for k in ("sortie_time_s", "endurance_s", "reserve_s")}
    delay = _optional_seconds(props, "launch_delay_s", where)
    return UavPathRecord(
        uav_id, lon, lat, alt, agl, times, float(length), float(speed),
        launch_lonlat=_optional_lonlat(props, "launch", where),
        recovery_lonlat=_optional_lonlat(props, "recovery", where),
        launch_delay_s=delay if delay is not None else 0.0,
        limits=_optional_limits(props.get("limits"), where),
        **sortie,
    )  # fmt: skip


def _optional_seconds(props: dict[str, Any], name: str, where: str) -> float | None:
    value = props.get(name)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
        raise PlanFormatError(f"{where}: {name} must be a finite number >= 0 or null, got {value!r}")
    return float(value)


def _optional_lonlat(props: dict[str, Any], name: str, where: str) -> tuple[float, float] | None:
    value = props.get(name)
    if value is None:
        return None
    ok = (
        isinstance(value, list)
        and len(value) == 2
        and all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in value)
    )
    if not ok or abs(value[0]) > 180 or abs(value[1]) > 90:
        raise PlanFormatError(f"{where}: {name} must be a [lon, lat] position, got {value!r}")
    return (float(value[0]), float(value[1]))


def _optional_limits(value: Any, where: str) -> VehicleLimits | None:
    if value is None:
        return None
    if not isinstance(value, dict) or not set(value) <= set(LIMIT_KEYS):
        raise PlanFormatError(f"{where}: limits must be an object with keys among {list(LIMIT_KEYS)}, got {value!r}")
    if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value.values()):
        raise PlanFormatError(f"{where}: limits must hold numbers, got {value!r}")
    try:
        return VehicleLimits(**{k: float(v) for k, v in value.items()})
    except InvalidScenarioError as err:
        raise PlanFormatError(f"{where}: limits.{err}") from None


def _numbers(value: Any, where: str, name: str, width: int | None = None, length: int | None = None) -> FloatArray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise PlanFormatError(f"{where}: {name} must hold numbers") from None
    if width is not None and (arr.ndim != 2 or arr.shape[1] != width):
        raise PlanFormatError(f"{where}: {name} must be a list of [lon, lat, alt_amsl_m] triples")
    if length is not None and arr.shape != (length,):
        raise PlanFormatError(f"{where}: {name} must have one value per vertex ({length}), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise PlanFormatError(f"{where}: {name} contains NaN or infinite values")
    return arr
