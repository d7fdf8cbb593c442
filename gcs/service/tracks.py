"""What happened: GPS tracks (``sar/<incident>/tracks/<track_id>``) and clues (``sar/<incident>/clues/<clue_id>``).

A track is a GeoJSON Feature LineString of ``[lon, lat]`` or ``[lon, lat, alt_amsl_m]`` vertices with
``properties.kind`` (``searcher`` or ``uav``), ``properties.times_utc`` (one ISO 8601 time with a zone per
vertex, non-decreasing) and optionally ``properties.detection``; or GPX 1.1 bytes with one ``<trk>`` (read by
:mod:`gcs.inputs.gpx`). Puts on the same id extend the track (:func:`merge_tracks`); what is stored is the
union, as the canonical GeoJSON of :func:`track_payload`, so a restart replays exactly the acknowledged track.

A clue is a GeoJSON Point Feature with ``properties.time_utc``, ``kind`` (free text), ``confidence`` in [0, 1]
and optionally ``sigma_m``. Both are documented in ``docs/api.md`` (4.7, 4.8); :mod:`gcs.service.belief` turns
them into the planner's :class:`planner.belief_update.Observed` (the updated belief, and ``pos`` plans at a time).
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from dataclasses import field as dataclass_field
from typing import Any

from gcs.inputs.gpx import GpxError, read_gpx_tracks
from gcs.service.intake import LonLat, TrackDefaults, _feature, _number, lonlat
from gcs.service.protocol import ENC_GPX, Code, ServiceError
from gcs.service.times import format_utc, parse_time

TRACK_KINDS = ("searcher", "uav")
DETECTION_KEYS = {"searcher": ("radius_m", "p"), "uav": ("camera_fov_deg",)}

Vertex = tuple[int, float, float, float | None]  # (time in microseconds since the epoch, lon, lat, alt_amsl_m)


@dataclass(frozen=True, slots=True)
class TrackInput:
    """A track: vertices ordered by time (``times_us``: microseconds since 1970-01-01 UTC), the altitude
    ``None`` where a vertex has none. ``detection`` is resolved (defaults filled); ``detection_given``
    says whether the put named one (an extension without one keeps the stored track's)."""

    track_id: str
    kind: str
    vertices: tuple[Vertex, ...]
    detection: Mapping[str, float]
    detection_given: bool = dataclass_field(default=True, compare=False)

    @property
    def first_utc(self) -> str:
        return format_utc(self.vertices[0][0])

    @property
    def last_utc(self) -> str:
        return format_utc(self.vertices[-1][0])


@dataclass(frozen=True, slots=True)
class ClueInput:
    """A clue: where, when (microseconds since the epoch), what (free text), how sure, how precise."""

    clue_id: str
    lonlat: LonLat
    time_us: int
    kind: str
    confidence: float
    sigma_m: float


def is_gpx(payload: bytes) -> bool:
    """A GPX document by its content: it starts (after a BOM and blanks) with ``<?xml`` or ``<gpx``."""
    head = payload[:64].lstrip(b"\xef\xbb\xbf \t\r\n")
    return head.startswith(b"<?xml") or head.startswith(b"<gpx")


def _detection(kind: str, value: Any, defaults: TrackDefaults) -> dict[str, float]:
    base = (
        {"radius_m": defaults.searcher_radius_m, "p": defaults.searcher_p}
        if kind == "searcher"
        else {"camera_fov_deg": defaults.camera_fov_deg}
    )
    if value is None:
        return base
    field = "properties.detection"
    if not isinstance(value, dict):
        raise ServiceError(Code.INVALID_VALUE, f"must be an object, got {value!r}", field)
    unknown = sorted(set(value) - set(DETECTION_KEYS[kind]))
    if unknown:
        raise ServiceError(
            Code.INVALID_VALUE, f"unknown key for a {kind} track (known: {list(DETECTION_KEYS[kind])})",
            f"{field}.{unknown[0]}",
        )  # fmt: skip
    if "radius_m" in value:
        base["radius_m"] = _number(value["radius_m"], f"{field}.radius_m", "m", lambda v: v > 0, ">")
    if "p" in value:
        base["p"] = _number(value["p"], f"{field}.p", "(probability)", lambda v: 0 <= v <= 1, "in [0, 1]")
    if "camera_fov_deg" in value:
        base["camera_fov_deg"] = _number(
            value["camera_fov_deg"], f"{field}.camera_fov_deg", "degrees", lambda v: 0 < v < 180, "in (0, 180)"
        )
    return base


def _kind(value: Any, field: str) -> str:
    if value not in TRACK_KINDS:
        raise ServiceError(Code.INVALID_VALUE, f"must be one of {list(TRACK_KINDS)}, got {value!r}", field)
    return str(value)


def _vertex_position(value: Any, field: str) -> tuple[float, float, float | None]:
    lon, lat = lonlat(value, field)
    if len(value) > 3:
        raise ServiceError(Code.INVALID_GEOJSON, f"must be [lon, lat] or [lon, lat, alt_amsl_m], got {value!r}", field)
    alt = _number(value[2], f"{field}[2]", "m") if len(value) == 3 else None
    return lon, lat, alt


def _checked_order(vertices: list[Vertex], field: str) -> tuple[Vertex, ...]:
    for i in range(1, len(vertices)):
        if vertices[i][0] < vertices[i - 1][0]:
            raise ServiceError(
                Code.INVALID_VALUE,
                f"earlier than the vertex before it ({format_utc(vertices[i][0])} < "
                f"{format_utc(vertices[i - 1][0])}); times must not decrease",
                f"{field}[{i}]",
            )
    return tuple(vertices)


def parse_track_geojson(track_id: str, payload: bytes, defaults: TrackDefaults) -> TrackInput:
    geometry, props = _feature(payload, "track", ("LineString",))
    coords = geometry.get("coordinates")
    if not isinstance(coords, list) or not coords:
        raise ServiceError(
            Code.INVALID_GEOJSON,
            f"a LineString needs a list of positions, got {coords!r}"[:200],
            "geometry.coordinates",
        )
    positions = [_vertex_position(c, f"geometry.coordinates[{i}]") for i, c in enumerate(coords)]
    if "kind" not in props:
        raise ServiceError(
            Code.INVALID_GEOJSON, f"a track needs properties.kind ({list(TRACK_KINDS)})", "properties.kind"
        )
    kind = _kind(props["kind"], "properties.kind")
    times = props.get("times_utc")
    if not isinstance(times, list):
        raise ServiceError(
            Code.INVALID_GEOJSON, f"a track needs properties.times_utc, a list of times, got {times!r}"[:200],
            "properties.times_utc",
        )  # fmt: skip
    if len(times) != len(positions):
        raise ServiceError(
            Code.INVALID_VALUE,
            f"needs one time per vertex: {len(times)} times for {len(positions)} vertices",
            "properties.times_utc",
        )
    stamps = [parse_time(t, f"properties.times_utc[{i}]") for i, t in enumerate(times)]
    vertices = [(t, *pos) for t, pos in zip(stamps, positions, strict=True)]
    return TrackInput(
        track_id=track_id,
        kind=kind,
        vertices=_checked_order(vertices, "properties.times_utc"),
        detection=_detection(kind, props.get("detection"), defaults),
        detection_given="detection" in props,
    )


def _gpx_kind(payload: bytes) -> str:
    """The ``<type>`` of the GPX's track when it is ``searcher`` or ``uav`` (any case), else ``searcher``."""
    root = ET.fromstring(payload)
    ns = root.tag[1:].split("}", 1)[0] if root.tag.startswith("{") else ""
    found = root.find(f"{{{ns}}}trk/{{{ns}}}type")
    text = (found.text or "").strip().lower() if found is not None else ""
    return text if text in TRACK_KINDS else "searcher"


def _gpx_field(message: str) -> str | None:
    """The element a :class:`GpxError` names (``trk[0]/trkseg[0]/trkpt[3]/time``), if any."""
    head = message.split(": ", 1)[0]
    return head if head.startswith("trk") else None


def parse_track_gpx(track_id: str, payload: bytes, defaults: TrackDefaults) -> TrackInput:
    """A GPX document with exactly one ``<trk>`` whose points all have a ``<time>``; ``<ele>`` is the altitude."""
    try:
        tracks = read_gpx_tracks(payload)
    except GpxError as err:
        field = _gpx_field(str(err))
        raise ServiceError(Code.INVALID_VALUE if field else Code.MALFORMED, f"GPX: {err}", field) from None
    if len(tracks) != 1:
        raise ServiceError(Code.INVALID_VALUE, f"GPX: a track put holds one <trk>, got {len(tracks)}", "trk")
    trk = tracks[0]
    if trk.times_s is None:
        raise ServiceError(
            Code.INVALID_VALUE, "GPX: the track's points have no <time>", "trk[0]/trkseg[0]/trkpt[0]/time"
        )
    vertices = [
        (round(float(t) * 1e6), float(lon), float(lat), None if math.isnan(e) else float(e))
        for t, lon, lat, e in zip(trk.times_s, trk.lon_deg, trk.lat_deg, trk.ele_m, strict=True)
    ]
    kind = _gpx_kind(payload)
    return TrackInput(track_id, kind, tuple(vertices), _detection(kind, None, defaults), detection_given=False)


def parse_track(track_id: str, payload: bytes, defaults: TrackDefaults, encoding: str | None = None) -> TrackInput:
    """GPX when the put's encoding is ``application/gpx+xml`` or the payload looks like XML, else GeoJSON."""
    if (encoding or "").split(";", 1)[0].strip() == ENC_GPX or is_gpx(payload):
        return parse_track_gpx(track_id, payload, defaults)
    return parse_track_geojson(track_id, payload, defaults)


def merge_tracks(stored: TrackInput, new: TrackInput) -> TrackInput:
    """``stored`` extended by ``new``: the union of their vertices ordered by time (a stored vertex before a new
    one at the same time), exact duplicates dropped; ``new``'s detection if the put named one. A put of another
    kind is refused (``invalid_value``, ``properties.kind``)."""
    if new.kind != stored.kind:
        raise ServiceError(
            Code.INVALID_VALUE,
            f"track {stored.track_id!r} is a {stored.kind} track; a put extending it cannot make it {new.kind!r}",
            "properties.kind",
        )
    seen: set[Vertex] = set()
    merged = []
    for v in sorted((*stored.vertices, *new.vertices), key=lambda v: v[0]):
        if v not in seen:
            seen.add(v)
            merged.append(v)
    detection = new.detection if new.detection_given else stored.detection
    return TrackInput(
        stored.track_id, stored.kind, tuple(merged), detection, stored.detection_given or new.detection_given
    )


def track_feature(track: TrackInput) -> dict[str, Any]:
    """The track as the canonical GeoJSON Feature it is stored as (and that :func:`parse_track_geojson` reads)."""
    coords = [[lon, lat] if alt is None else [lon, lat, alt] for _, lon, lat, alt in track.vertices]
    return {
        "type": "Feature",
        "id": track.track_id,
        "geometry": {"type": "LineString", "coordinates": coords},
        "properties": {
            "kind": track.kind,
            "times_utc": [format_utc(t) for t, *_ in track.vertices],
            "detection": dict(track.detection),
        },
    }


def track_payload(track: TrackInput) -> bytes:
    return json.dumps(track_feature(track), separators=(",", ":"), allow_nan=False).encode()


def parse_clue(clue_id: str, payload: bytes, defaults: TrackDefaults) -> ClueInput:
    geometry, props = _feature(payload, "clue", ("Point",))
    position = lonlat(geometry.get("coordinates"), "geometry.coordinates")
    for name in ("time_utc", "kind", "confidence"):
        if name not in props:
            raise ServiceError(Code.INVALID_GEOJSON, f"a clue needs properties.{name}", f"properties.{name}")
    kind = props["kind"]
    if not isinstance(kind, str) or not kind.strip() or len(kind) > 200:
        raise ServiceError(Code.INVALID_VALUE, f"must be a non-empty string (<= 200 characters), got {kind!r}"[:240],
                           "properties.kind")  # fmt: skip
    confidence = _number(
        props["confidence"], "properties.confidence", "(probability)", lambda v: 0 <= v <= 1, "in [0, 1]"
    )
    sigma = props.get("sigma_m", defaults.clue_sigma_m)
    return ClueInput(
        clue_id=clue_id,
        lonlat=position,
        time_us=parse_time(props["time_utc"], "properties.time_utc"),
        kind=kind.strip(),
        confidence=confidence,
        sigma_m=_number(sigma, "properties.sigma_m", "m", lambda v: v > 0, ">"),
    )
