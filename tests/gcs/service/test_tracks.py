"""Decoding of tracks (GeoJSON LineString and GPX) and clues, and the extension of a held track."""

from __future__ import annotations

import json
from typing import Any

import pytest

from gcs.service.protocol import ENC_GPX, Code, ServiceError
from gcs.service.registry import parse_record
from gcs.service.tracks import ClueInput, TrackInput, format_utc, merge_tracks, parse_time, track_payload
from tests.gcs.service.helpers import LAT0, LON0, RULES

T0 = "2026-05-01T10:00:00Z"


def track(n: int = 3, start_s: int = 0, kind: str = "searcher", **props: Any) -> dict[str, Any]:
    coords = [[LON0 + 0.0001 * (start_s + i), LAT0, 500.0 + start_s + i] for i in range(n)]
    times = [format_utc(parse_time(T0, "t") + (start_s + i) * 60_000_000) for i in range(n)]
    base: dict[str, Any] = {"kind": kind, "times_utc": times}
    base.update(props)
    return {"type": "Feature", "geometry": {"type": "LineString", "coordinates": coords}, "properties": base}


def clue(**props: Any) -> dict[str, Any]:
    base: dict[str, Any] = {"time_utc": T0, "kind": "footprint", "confidence": 0.6}
    base.update(props)
    return {"type": "Feature", "geometry": {"type": "Point", "coordinates": [LON0, LAT0]}, "properties": base}


def parse_track(doc: dict[str, Any] | bytes, encoding: str | None = None) -> TrackInput:
    payload = doc if isinstance(doc, bytes) else json.dumps(doc).encode()
    record = parse_record("tracks", "t1", payload, RULES, encoding)
    assert isinstance(record, TrackInput)
    return record


def refused(kind: str, payload: bytes) -> ServiceError:
    with pytest.raises(ServiceError) as info:
        parse_record(kind, "x1", payload, RULES)
    return info.value


GPX = b"""<?xml version="1.0" encoding="UTF-8"?>
<gpx version="1.1" creator="test" xmlns="http://www.topografix.com/GPX/1/1">
  <trk><name>team 3</name><type>%s</type><trkseg>
    <trkpt lat="47.39" lon="8.54"><ele>510.5</ele><time>2026-05-01T10:00:00Z</time></trkpt>
    <trkpt lat="47.391" lon="8.541"><time>2026-05-01T10:01:00Z</time></trkpt>
  </trkseg></trk>
</gpx>"""


def test_a_track_with_its_defaults() -> None:
    t = parse_track(track())
    assert t.kind == "searcher" and len(t.vertices) == 3
    assert t.vertices[0][1:] == (LON0, LAT0, 500.0)
    assert t.first_utc == T0 and t.last_utc == "2026-05-01T10:02:00Z"
    assert dict(t.detection) == {"radius_m": 10.0, "p": 0.7}
    uav = parse_track(track(kind="uav", detection={"camera_fov_deg": 70}))
    assert dict(uav.detection) == {"camera_fov_deg": 70.0}
    assert dict(parse_track(track(kind="uav")).detection) == {"camera_fov_deg": 60.0}


def test_times_with_a_zone_offset_and_two_dimensional_vertices() -> None:
    doc = track(2)
    doc["geometry"]["coordinates"] = [[LON0, LAT0], [LON0 + 0.001, LAT0]]
    doc["properties"]["times_utc"] = ["2026-05-01T12:00:00+02:00", "2026-05-01T10:00:00.5Z"]
    t = parse_track(doc)
    assert [v[3] for v in t.vertices] == [None, None]
    assert t.first_utc == T0 and t.last_utc == "2026-05-01T10:00:00.500000Z"


@pytest.mark.parametrize(
    ("change", "code", "field"),
    [
        ({"times_utc": [T0, T0]}, Code.INVALID_VALUE, "properties.times_utc"),
        (
            {"times_utc": [T0, "2026-05-01T10:05:00Z", "2026-05-01T10:04:00Z"]},
            Code.INVALID_VALUE,
            "properties.times_utc[2]",
        ),
        (
            {"times_utc": [T0, "2026-05-01T10:01:00", "2026-05-01T10:02:00Z"]},
            Code.INVALID_VALUE,
            "properties.times_utc[1]",
        ),
        ({"times_utc": [T0, "yesterday", T0]}, Code.INVALID_VALUE, "properties.times_utc[1]"),
        ({"kind": "dog"}, Code.INVALID_VALUE, "properties.kind"),
        ({"detection": {"p": 1.5}}, Code.INVALID_VALUE, "properties.detection.p"),
        ({"detection": {"camera_fov_deg": 60}}, Code.INVALID_VALUE, "properties.detection.camera_fov_deg"),
        ({"detection": {"radius_m": 0}}, Code.INVALID_VALUE, "properties.detection.radius_m"),
    ],
)
def test_bad_tracks_are_refused_naming_the_field(change: dict[str, Any], code: str, field: str) -> None:
    doc = track()
    doc["properties"].update(change)
    err = refused("tracks", json.dumps(doc).encode())
    assert (err.code, err.field) == (code, field)


def test_bad_coordinates_and_missing_properties() -> None:
    doc = track()
    text = json.dumps(doc).replace("500.0", "1e999", 1)
    assert refused("tracks", text.encode()).field == "geometry.coordinates[0][2]"
    doc["geometry"]["coordinates"][1][0] = 200.0
    assert refused("tracks", json.dumps(doc).encode()).field == "geometry.coordinates[1][0]"
    assert refused("tracks", b'{"type": "Feature", "geometry": {"type": "Point", "coordinates": [8, 47]}}').field == (
        "geometry.type"
    )
    doc = track()
    del doc["properties"]["kind"]
    assert refused("tracks", json.dumps(doc).encode()).field == "properties.kind"
    assert refused("tracks", b"[1, 2").code == Code.MALFORMED


def test_extension_merges_by_time_and_drops_duplicates() -> None:
    first = parse_track(track(3, 0, detection={"radius_m": 25.0}))
    second = parse_track(track(3, 2))  # its first vertex repeats the first half's last
    merged = merge_tracks(first, second)
    assert len(merged.vertices) == 5
    assert [v[0] for v in merged.vertices] == sorted(v[0] for v in merged.vertices)
    assert merged.detection["radius_m"] == 25.0  # the extension named no detection: the stored one stays
    earlier = merge_tracks(merged, parse_track(track(1, -5)))
    assert earlier.vertices[0][0] < merged.vertices[0][0] and len(earlier.vertices) == 6
    with pytest.raises(ServiceError) as info:
        merge_tracks(merged, parse_track(track(2, 9, kind="uav")))
    assert info.value.field == "properties.kind"


def test_the_stored_form_reads_back_the_same() -> None:
    t = merge_tracks(parse_track(track(3, 0)), parse_track(GPX % b"searcher"))
    back = parse_record("tracks", "t1", track_payload(t), RULES)
    assert back == t


def test_gpx_tracks() -> None:
    t = parse_track(GPX % b"")
    assert t.kind == "searcher" and len(t.vertices) == 2
    assert t.vertices[0][1:] == (8.54, 47.39, 510.5) and t.vertices[1][3] is None
    assert t.first_utc == T0
    assert parse_track(GPX % b"UAV").kind == "uav"
    assert parse_track(GPX % b"hiking").kind == "searcher"
    assert parse_track(b"\n  " + (GPX % b"").split(b"?>", 1)[1]).kind == "searcher"  # no declaration
    with pytest.raises(ServiceError, match="GPX"):  # the put's encoding says GPX: read as GPX whatever it holds
        parse_record("tracks", "t1", json.dumps(track()).encode(), RULES, f"{ENC_GPX};x")
    bad = GPX.replace(b"10:01:00Z", b"09:00:00Z") % b""
    err = refused("tracks", bad)
    assert (err.code, err.field) == (Code.INVALID_VALUE, "trk[0]/trkseg[0]/trkpt[1]/time")
    assert refused("tracks", b"<gpx><trk>").code == Code.MALFORMED


def test_clues() -> None:
    c = parse_record("clues", "c1", json.dumps(clue()).encode(), RULES)
    assert isinstance(c, ClueInput)
    assert (c.kind, c.confidence, c.sigma_m, format_utc(c.time_us)) == ("footprint", 0.6, 100.0, T0)
    c2 = parse_record("clues", "c1", json.dumps(clue(sigma_m=30, kind="item")).encode(), RULES)
    assert isinstance(c2, ClueInput) and c2.sigma_m == 30.0
    for change, field in [
        ({"confidence": 1.2}, "properties.confidence"),
        ({"confidence": -0.1}, "properties.confidence"),
        ({"sigma_m": 0}, "properties.sigma_m"),
        ({"time_utc": "2026-05-01T10:00:00"}, "properties.time_utc"),
        ({"kind": ""}, "properties.kind"),
    ]:
        assert refused("clues", json.dumps(clue(**change)).encode()).field == field
    doc = clue()
    del doc["properties"]["confidence"]
    assert refused("clues", json.dumps(doc).encode()).field == "properties.confidence"


def test_put_tracks_file_gpx_and_geojson(tmp_path: Any) -> None:
    from gcs.commands.put import KINDS, items_from_file
    from gcs.service.client import _put_encoding

    gpx = tmp_path / "team3.gpx"
    gpx.write_bytes(GPX % b"")
    (item,), skipped = items_from_file(KINDS["tracks"], gpx, None)
    assert (item.kind, item.item_id, skipped) == ("tracks", "team3", ())
    assert _put_encoding(item) == ENC_GPX
    geo = tmp_path / "t.geojson"
    geo.write_text(json.dumps({**track(), "id": "uav1-log"}))
    (item,), _ = items_from_file(KINDS["track"], geo, None)
    assert (item.item_id, _put_encoding(item)) == ("uav1-log", "application/geo+json")
    (item,), _ = items_from_file(KINDS["clue"], geo, "c7")
    assert (item.kind, item.item_id) == ("clues", "c7")
