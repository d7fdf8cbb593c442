"""GPX tracks (``<trk>``) as searcher tracks: ``(lon, lat, ele, time)`` arrays per track (``docs/api.md``,
"GPX tracks"). GPX 1.1 and 1.0 namespaces are read; each error names the element (``trk[0]/trkseg[1]/trkpt[3]``)."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from gcs.errors import GcsError

FloatArray = NDArray[np.float64]
NAMESPACES = ("http://www.topografix.com/GPX/1/1", "http://www.topografix.com/GPX/1/0")


class GpxError(GcsError, ValueError):
    """A GPX document that cannot be read as tracks; the message names the element."""


@dataclass(frozen=True, slots=True)
class GpxTrack:
    """One ``<trk>``, its segments joined in order: ``(n,)`` arrays. ``ele_m`` is NaN where a point has no
    ``<ele>``; ``times_s`` (POSIX seconds, UTC) is ``None`` when no point has a ``<time>``."""

    name: str
    lon_deg: FloatArray
    lat_deg: FloatArray
    ele_m: FloatArray
    times_s: FloatArray | None


def _time_s(text: str | None, where: str) -> float:
    value = (text or "").strip()
    try:
        stamp = datetime.fromisoformat(value)
    except ValueError:
        raise GpxError(f"{where}/time: not an ISO 8601 time, got {value!r}") from None
    if stamp.tzinfo is None:
        stamp = stamp.replace(tzinfo=UTC)  # GPX times are UTC
    return stamp.timestamp()


def _float(text: str | None, where: str, what: str) -> float:
    try:
        value = float((text or "").strip())
    except ValueError:
        raise GpxError(f"{where}: {what} must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise GpxError(f"{where}: {what} must be finite, got {text!r}")
    return value


def _point(pt: ET.Element, ns: str, where: str) -> tuple[float, float, float, float | None]:
    lat = _float(pt.get("lat"), where, "lat")
    lon = _float(pt.get("lon"), where, "lon")
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise GpxError(f"{where}: lat/lon out of range, got lat {lat}, lon {lon}")
    ele_el = pt.find(f"{{{ns}}}ele")
    ele = math.nan if ele_el is None else _float(ele_el.text, f"{where}/ele", "ele")
    time_el = pt.find(f"{{{ns}}}time")
    return lon, lat, ele, None if time_el is None else _time_s(time_el.text, where)


def _track(trk: ET.Element, ns: str, index: int) -> GpxTrack:
    name_el = trk.find(f"{{{ns}}}name")
    rows = []
    for s, seg in enumerate(trk.findall(f"{{{ns}}}trkseg")):
        for i, pt in enumerate(seg.findall(f"{{{ns}}}trkpt")):
            rows.append(
                (f"trk[{index}]/trkseg[{s}]/trkpt[{i}]", _point(pt, ns, f"trk[{index}]/trkseg[{s}]/trkpt[{i}]"))
            )
    if not rows:
        raise GpxError(f"trk[{index}]: has no trkpt")
    timed = [r for r in rows if r[1][3] is not None]
    if timed and len(timed) != len(rows):
        untimed = next(w for w, r in rows if r[3] is None)
        raise GpxError(f"{untimed}: has no time while other points of the track have one")
    times = np.array([r[3] for _, r in rows], dtype=np.float64) if timed else None
    if times is not None:
        back = np.flatnonzero(np.diff(times) < 0)
        if back.size:
            raise GpxError(
                f"{rows[int(back[0]) + 1][0]}/time: earlier than the point before it (times must not decrease)"
            )
    return GpxTrack(
        name=(name_el.text or "").strip() if name_el is not None else f"trk{index}",
        lon_deg=np.array([r[0] for _, r in rows]),
        lat_deg=np.array([r[1] for _, r in rows]),
        ele_m=np.array([r[2] for _, r in rows]),
        times_s=times,
    )


def read_gpx_tracks(source: bytes | Path) -> list[GpxTrack]:
    """The ``<trk>`` tracks of a GPX document (bytes or a file), in document order; at least one."""
    data = source.read_bytes() if isinstance(source, Path) else source
    try:
        root = ET.fromstring(data)
    except ET.ParseError as err:
        raise GpxError(f"not well-formed XML: {err}") from None
    ns = root.tag[1:].split("}", 1)[0] if root.tag.startswith("{") else ""
    if root.tag != f"{{{ns}}}gpx" or ns not in NAMESPACES:
        raise GpxError(f"root must be <gpx> in namespace {NAMESPACES[0]} (or 1.0), got {root.tag!r}")
    tracks = [_track(trk, ns, i) for i, trk in enumerate(root.findall(f"{{{ns}}}trk"))]
    if not tracks:
        raise GpxError("the GPX holds no <trk> track")
    return tracks
