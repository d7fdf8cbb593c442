"""``sar-gcs export caltopo|gpx`` written from real plan documents and read back; GPX tracks read as searcher tracks."""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gcs import cli
from gcs.geo.frames import frame_near
from gcs.inputs.gpx import GpxError, read_gpx_tracks
from gcs.outputs.caltopo import PALETTE, swath_m
from gcs.outputs.plan_geojson import write_plan
from planner.flight import Wind
from tests.gcs.test_plan_geojson import _document

GPX = "{http://www.topografix.com/GPX/1/1}"
FOV_DEG = 60.0  # config/default.toml [uav] camera_fov_deg


def _area_m2(frame: Any, ring: list[list[float]]) -> float:
    xy = frame.to_enu_m([p[0] for p in ring], [p[1] for p in ring])
    x, y = xy[:, 0], xy[:, 1]
    return abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))) / 2.0


def _inside(point: np.ndarray, ring: np.ndarray) -> bool:
    x, y = point
    inside = False
    for (x1, y1), (x2, y2) in zip(ring[:-1], ring[1:], strict=True):
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


def _two_uav_plan(tmp_path: Path) -> tuple[Path, dict[str, Any]]:
    doc, _ = _document(Wind())
    (path,) = [f for f in doc["features"] if f["properties"]["kind"] == "uav_path"]
    second = json.loads(json.dumps(path))
    second["properties"]["uav_id"] = "uav2"
    second["geometry"]["coordinates"] = [[c[0] + 0.002, c[1], c[2]] for c in path["geometry"]["coordinates"]]
    doc["features"].append(second)
    plan = tmp_path / "plan.geojson"
    write_plan(plan, doc)
    return plan, doc


def _run(*args: str) -> int:
    return cli.main(list(args))


def test_the_caltopo_export_round_trips_routes_and_sweeps_the_swath(tmp_path: Path) -> None:
    plan, doc = _two_uav_plan(tmp_path)
    out = tmp_path / "caltopo.json"
    assert _run("export", "caltopo", "--plan", str(plan), "--out", str(out)) == 0
    exported = json.loads(out.read_text())
    assert exported["type"] == "FeatureCollection" and len(exported["features"]) == 4
    paths = [f for f in doc["features"] if f["properties"]["kind"] == "uav_path"]
    for i, path in enumerate(paths):
        route, swept = exported["features"][2 * i : 2 * i + 2]
        uav = path["properties"]["uav_id"]
        assert route["properties"]["class"] == swept["properties"]["class"] == "Shape"
        assert route["properties"]["title"] == f"UAV {uav}" and route["properties"]["stroke"] == PALETTE[i]
        assert swept["properties"]["fill"] == PALETTE[i] and 0 < swept["properties"]["fill-opacity"] < 1
        want = np.array(path["geometry"]["coordinates"])[:, :2]
        got = np.array(route["geometry"]["coordinates"])
        assert got.shape == want.shape and np.max(np.abs(got - want)) <= 1e-9
        description = route["properties"]["description"]
        swath = float(swath_m(40.0, FOV_DEG))
        assert "40-40 m AGL" in description and f"swath {swath:.0f}-{swath:.0f} m" in description
        assert f"{path['properties']['length_m'] / 1000:.2f} km" in description and "sortie time" in description
        assert swept["geometry"]["type"] == "Polygon"
        outer = swept["geometry"]["coordinates"][0]
        frame = frame_near(outer[0][0], outer[0][1])
        ring_xy = frame.to_enu_m([p[0] for p in outer], [p[1] for p in outer])
        route_xy = frame.to_enu_m(want[:, 0], want[:, 1])
        assert all(_inside(p, ring_xy) for p in route_xy)
        length_m = float(np.sum(np.linalg.norm(np.diff(route_xy, axis=0), axis=1)))  # ground length, straight
        expected = length_m * swath + math.pi * (swath / 2) ** 2  # a capsule: rectangle and two half-discs
        assert _area_m2(frame, outer) == pytest.approx(expected, rel=0.02)
        assert len(swept["geometry"]["coordinates"]) == 1  # a straight route leaves no holes


def test_the_gpx_export_is_gpx_11_with_the_plans_points(tmp_path: Path) -> None:
    plan, doc = _two_uav_plan(tmp_path)
    out = tmp_path / "plan.gpx"
    assert _run("export", "gpx", "--plan", str(plan), "--out", str(out)) == 0
    root = ET.parse(out).getroot()
    assert root.tag == f"{GPX}gpx" and root.get("version") == "1.1" and root.get("creator") == "sar-gcs"
    routes = root.findall(f"{GPX}rte")
    paths = [f for f in doc["features"] if f["properties"]["kind"] == "uav_path"]
    assert [r.findtext(f"{GPX}name") for r in routes] == ["UAV uav1", "UAV uav2"]
    for rte, path in zip(routes, paths, strict=True):
        points = [
            [float(p.get("lon")), float(p.get("lat")), float(p.findtext(f"{GPX}ele"))]  # type: ignore[arg-type]
            for p in rte.findall(f"{GPX}rtept")
        ]
        assert points == path["geometry"]["coordinates"]
    assert not list(tmp_path.glob("*.tmp"))


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (None, "cannot read plan"),
        ("{not json", "not valid JSON"),
        ('{"type": "FeatureCollection", "features": []}', "no uav_path"),
        ('{"type": "Feature"}', "FeatureCollection"),
    ],
)
def test_a_bad_plan_exits_2_with_a_message(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str | None, message: str
) -> None:
    plan = tmp_path / "plan.geojson"
    if content is not None:
        plan.write_text(content)
    out = tmp_path / "x.gpx"
    for fmt in ("caltopo", "gpx"):
        assert _run("export", fmt, "--plan", str(plan), "--out", str(out)) == 2
        err = capsys.readouterr().err
        assert err.startswith("sar-gcs export: error:") and message in err, err
    assert not out.exists()


def _gpx(points: str) -> bytes:
    return (
        '<?xml version="1.0"?><gpx xmlns="http://www.topografix.com/GPX/1/1" version="1.1" creator="t">'
        f"<trk><name>Team 1</name><trkseg>{points}</trkseg></trk></gpx>"
    ).encode()


def test_gpx_tracks_read_as_lon_lat_ele_time() -> None:
    (track,) = read_gpx_tracks(
        _gpx(
            '<trkpt lat="37.1" lon="-80.5"><ele>600.5</ele><time>2024-06-10T12:00:00Z</time></trkpt>'
            '<trkpt lat="37.2" lon="-80.4"><time>2024-06-10T12:00:30+00:00</time></trkpt>'
        )
    )
    assert (
        track.name == "Team 1" and track.lon_deg.tolist() == [-80.5, -80.4] and track.lat_deg.tolist() == [37.1, 37.2]
    )
    assert track.ele_m[0] == 600.5 and math.isnan(track.ele_m[1])
    assert track.times_s is not None and np.diff(track.times_s).tolist() == [30.0]


@pytest.mark.parametrize(
    ("points", "message"),
    [
        ("", "trk[0]: has no trkpt"),
        ('<trkpt lat="37.1" lon="-80.5"><time>noon</time></trkpt>', "trk[0]/trkseg[0]/trkpt[0]/time: not an ISO 8601"),
        (
            '<trkpt lat="37.1" lon="-80.5"><time>2024-06-10T12:00:30Z</time></trkpt>'
            '<trkpt lat="37.1" lon="-80.5"><time>2024-06-10T12:00:00Z</time></trkpt>',
            "trk[0]/trkseg[0]/trkpt[1]/time: earlier than the point before it",
        ),
        (
            '<trkpt lat="37.1" lon="-80.5"><time>2024-06-10T12:00:30Z</time></trkpt><trkpt lat="37.1" lon="-80.5"/>',
            "trk[0]/trkseg[0]/trkpt[1]: has no time",
        ),
        ('<trkpt lat="97.1" lon="-80.5"/>', "out of range"),
        ('<trkpt lat="x" lon="-80.5"/>', "lat must be a number"),
    ],
)
def test_bad_gpx_tracks_are_refused_naming_the_point(points: str, message: str) -> None:
    with pytest.raises(GpxError, match=None) as info:
        read_gpx_tracks(_gpx(points))
    assert message in str(info.value)


def test_a_gpx_without_tracks_or_not_gpx_is_refused() -> None:
    with pytest.raises(GpxError, match="no <trk>"):
        read_gpx_tracks(b'<gpx xmlns="http://www.topografix.com/GPX/1/1" version="1.1" creator="t"/>')
    with pytest.raises(GpxError, match="root must be <gpx>"):
        read_gpx_tracks(b"<kml/>")
    with pytest.raises(GpxError, match="not well-formed"):
        read_gpx_tracks(b"<gpx")
