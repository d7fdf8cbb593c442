"""A plan as GPX 1.1 routes (``sar-gcs export gpx``; ``docs/exports.md``): one ``<rte>`` per UAV, named
``UAV <uav_id>``, with one ``<rtept lat lon><ele>`` per plan vertex (heights AMSL, metres, the plan's datum)."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

from gcs.outputs.plan_geojson import PlanDocument

GPX_NS = "http://www.topografix.com/GPX/1/1"
GPX_SCHEMA = "http://www.topografix.com/GPX/1/1/gpx.xsd"
XSI_NS = "http://www.w3.org/2001/XMLSchema-instance"


def _sub(parent: ET.Element, tag: str, text: str | None = None, **attrib: str) -> ET.Element:
    element = ET.SubElement(parent, f"{{{GPX_NS}}}{tag}", attrib)
    if text is not None:
        element.text = text
    return element


def plan_gpx(plan: PlanDocument) -> bytes:
    """The GPX 1.1 document (UTF-8 bytes with its XML declaration)."""
    ET.register_namespace("", GPX_NS)
    ET.register_namespace("xsi", XSI_NS)
    root = ET.Element(
        f"{{{GPX_NS}}}gpx",
        {"version": "1.1", "creator": "sar-gcs", f"{{{XSI_NS}}}schemaLocation": f"{GPX_NS} {GPX_SCHEMA}"},
    )
    metadata = _sub(root, "metadata")
    _sub(metadata, "name", f"sar-gcs plan {plan.properties.get('scenario', '')}".strip())
    datum = plan.properties.get("vertical_datum")
    _sub(metadata, "desc", f"UAV routes; ele: metres above mean sea level ({datum or 'datum not recorded'})")
    for path in plan.uav_paths:
        rte = _sub(root, "rte")
        _sub(rte, "name", f"UAV {path.uav_id}")
        length = f"length {path.length_m:.0f} m"
        sortie = "" if path.sortie_time_s is None else f", sortie time {path.sortie_time_s:.0f} s"
        _sub(rte, "desc", length + sortie)
        for lon, lat, alt in zip(path.lon_deg, path.lat_deg, path.alt_amsl_m, strict=True):
            point = _sub(rte, "rtept", lat=repr(float(lat)), lon=repr(float(lon)))
            if math.isfinite(alt):
                _sub(point, "ele", repr(float(alt)))
    ET.indent(root)
    return bytes(ET.tostring(root, encoding="utf-8", xml_declaration=True)) + b"\n"


def write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to a temporary name beside ``path``, then rename it (readers never see half a file)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    tmp.replace(path)
