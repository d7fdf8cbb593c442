"""The whole plan as KML 2.2 for a command-post map (Google Earth, QGIS, CalTopo, ATAK import).

Folders (names are part of the format, ``docs/missions.md``):

- ``UAV missions``: per vehicle a ``LineString`` ``<uav_id> mission`` through the take-off point, the
  waypoints and the landing point (NAV_LAND, at the height it is reached) as uploaded, ``altitudeMode``
  ``absolute`` with the vehicles' AMSL heights, and a ``Point`` ``<uav_id> home``;
- ``Planned paths``: per vehicle the planner's path (``plan.geojson`` vertices, AMSL);
- ``No-fly zones``: each zone as a 72-gon ``Polygon`` on the ground, description with its radius;
- ``Sectors``: ground-search sectors as ``Polygon`` named by ``sector_id``;
- ``LKP``: the last known point.

KML's ``absolute`` heights are above the viewer's geoid (EGM96 in Google Earth), close to our AMSL heights.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from gcs.mission.checks import decode_flown
from gcs.mission.convert import ConvertedMission
from gcs.mission.site import MissionSite
from gcs.outputs.plan_geojson import PlanDocument

KML_NS = "http://www.opengis.net/kml/2.2"
CIRCLE_VERTICES = 72
STYLES = {  # KML colours are aabbggrr
    "mission": ("ff00a5ff", "00000000", 3),
    "planned": ("ff00ffff", "00000000", 1),
    "no_fly": ("ff0000ff", "550000ff", 2),
    "sector": ("ffff7f00", "33ff7f00", 2),
}


def _coords(points: Iterable[Sequence[float]]) -> str:
    return " ".join(",".join(f"{v:.8f}" if i < 2 else f"{v:.2f}" for i, v in enumerate(p)) for p in points)


def _sub(parent: ET.Element, tag: str, text: str | None = None) -> ET.Element:
    el = ET.SubElement(parent, tag)
    if text is not None:
        el.text = text
    return el


def _placemark(folder: ET.Element, name: str, style: str | None, description: str = "") -> ET.Element:
    pm = _sub(folder, "Placemark")
    _sub(pm, "name", name)
    if description:
        _sub(pm, "description", description)
    if style:
        _sub(pm, "styleUrl", f"#{style}")
    return pm


def _line(pm: ET.Element, points: Iterable[Sequence[float]], absolute: bool) -> None:
    ls = _sub(pm, "LineString")
    _sub(ls, "altitudeMode", "absolute" if absolute else "clampToGround")
    _sub(ls, "coordinates", _coords(points))


def _polygon(pm: ET.Element, ring_lon_lat: Sequence[Sequence[float]]) -> None:
    ring = list(ring_lon_lat)
    if ring[0] != ring[-1]:
        ring.append(ring[0])
    poly = _sub(pm, "Polygon")
    _sub(poly, "altitudeMode", "clampToGround")
    outer = _sub(_sub(poly, "outerBoundaryIs"), "LinearRing")
    _sub(outer, "coordinates", _coords(ring))


def _point(pm: ET.Element, lon_lat: Sequence[float]) -> None:
    _sub(_sub(pm, "Point"), "coordinates", _coords([lon_lat]))


def _styles(doc: ET.Element) -> None:
    for name, (line, fill, width) in STYLES.items():
        style = _sub(doc, "Style")
        style.set("id", name)
        ls = _sub(style, "LineStyle")
        _sub(ls, "color", line)
        _sub(ls, "width", str(width))
        _sub(_sub(style, "PolyStyle"), "color", fill)


def _features(doc: PlanDocument, kind: str) -> list[dict[str, Any]]:
    return [
        f
        for f in doc.geojson.get("features", [])
        if isinstance(f, dict) and (f.get("properties") or {}).get("kind") == kind
    ]


def plan_kml(doc: PlanDocument, missions: Sequence[ConvertedMission], site: MissionSite) -> str:
    """KML text of the plan and its converted missions (see the module docstring for the layout)."""
    root = ET.Element("kml", xmlns=KML_NS)
    document = _sub(root, "Document")
    _sub(document, "name", f"sar-gcs plan {doc.properties.get('scenario', '')}".strip())
    _styles(document)
    folder = _sub(document, "Folder")
    _sub(folder, "name", "UAV missions")
    for m in missions:
        flown = decode_flown(m.vehicle_mission, m.autopilot, site)
        amsl = site.vehicle_amsl_m(flown.positions_enu_m, flown.alt_amsl_m)
        lonlat = site.frame.to_wgs84_deg(flown.positions_enu_m)
        r = m.report
        desc = (
            f"{m.autopilot}, {r.mission_items} items, {r.waypoints} waypoints, min clearance {r.min_clearance_m:.1f} m"
        )
        _line(_placemark(folder, f"{m.uav_id} mission", "mission", desc), np.column_stack([lonlat, amsl]), True)
        _point(_placemark(folder, f"{m.uav_id} home", None), [r.home_lon_deg, r.home_lat_deg])
    folder = _sub(document, "Folder")
    _sub(folder, "name", "Planned paths")
    for p in doc.uav_paths:
        _line(
            _placemark(folder, f"{p.uav_id} planned", "planned"),
            np.column_stack([p.lon_deg, p.lat_deg, p.alt_amsl_m]),
            True,
        )
    folder = _sub(document, "Folder")
    _sub(folder, "name", "No-fly zones")
    for zone in site.no_fly_zones:
        a = np.linspace(0.0, 2.0 * math.pi, CIRCLE_VERTICES, endpoint=False)
        ring = zone.centre_enu_m + zone.radius_m * np.column_stack([np.cos(a), np.sin(a)])
        pm = _placemark(folder, zone.zone_id, "no_fly", f"no-fly zone, radius {zone.radius_m:g} m")
        _polygon(pm, site.frame.to_wgs84_deg(ring).tolist())
    folder = _sub(document, "Folder")
    _sub(folder, "name", "Sectors")
    for f in _features(doc, "sector"):
        _polygon(
            _placemark(folder, str(f["properties"].get("sector_id", "")), "sector"), f["geometry"]["coordinates"][0]
        )
    folder = _sub(document, "Folder")
    _sub(folder, "name", "LKP")
    for f in _features(doc, "lkp"):
        _point(_placemark(folder, "LKP", None, "last known point"), f["geometry"]["coordinates"])
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
