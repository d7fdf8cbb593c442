"""A plan as a CalTopo/SARTopo import (``sar-gcs export caltopo``; ``docs/exports.md``).

A GeoJSON FeatureCollection of CalTopo ``Shape`` objects: per UAV its route (LineString ``[lon, lat]``, the plan's
own vertices) and the ground its camera swept (Polygon). The swept area is the union, over the route's segments,
of the set of points within half the camera swath of the segment (a rectangle with round caps), the swath at the
lower of the segment's two heights above ground (``2 h tan(fov / 2)``). The union is rasterised on a grid of about
a tenth of the largest half-swath in the route's local metric frame and its outline traced by marching squares
(contourpy), so the outline is within about one grid cell of the exact one; holes (unswept ground between lanes)
are kept as the polygon's inner rings.
"""

from __future__ import annotations

import math
from typing import Any

import contourpy
import numpy as np
from numpy.typing import NDArray

from gcs.geo.frames import frame_near
from gcs.geo.geodetic import LocalFrame
from gcs.outputs.plan_geojson import PlanDocument, UavPathRecord

FloatArray = NDArray[np.float64]
# Distinct, colour-blind friendly stroke colours, one per UAV in plan order (repeating after eight).
PALETTE = ("#E6194B", "#4363D8", "#3CB44B", "#F58231", "#911EB4", "#42D4F4", "#F032E6", "#9A6324")
MAX_GRID_CELLS = 4_000_000


def swath_m(alt_agl_m: FloatArray | float, camera_fov_deg: float) -> FloatArray:
    """Across-track width of the ground a downward camera of full field of view ``camera_fov_deg`` sees."""
    return 2.0 * np.asarray(alt_agl_m, dtype=np.float64) * math.tan(math.radians(camera_fov_deg) / 2.0)


def _signed_area(ring: FloatArray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2.0


def swept_polygons(xy_m: FloatArray, half_width_m: FloatArray) -> list[list[FloatArray]]:
    """The outline of the union of capsules around segments ``xy_m[k] -> xy_m[k + 1]`` of radius
    ``half_width_m[k]``: polygons, each ``[outer, *holes]`` as closed ``(m, 2)`` rings (outer counter-clockwise)."""
    reach = float(np.max(half_width_m))
    lo, hi = xy_m.min(axis=0) - reach, xy_m.max(axis=0) + reach
    cell = reach / 10.0
    cell = max(cell, math.sqrt(float(np.prod(hi - lo)) / MAX_GRID_CELLS))
    radius = np.maximum(half_width_m, cell)
    lo, hi = lo - 2 * cell, hi + 2 * cell
    nx, ny = int(math.ceil((hi[0] - lo[0]) / cell)) + 1, int(math.ceil((hi[1] - lo[1]) / cell)) + 1
    xs, ys = lo[0] + cell * np.arange(nx), lo[1] + cell * np.arange(ny)
    mask = np.zeros((ny, nx), dtype=bool)
    for a, b, r in zip(xy_m[:-1], xy_m[1:], radius, strict=True):
        i0, i1 = np.searchsorted(xs, min(a[0], b[0]) - r), np.searchsorted(xs, max(a[0], b[0]) + r, side="right")
        j0, j1 = np.searchsorted(ys, min(a[1], b[1]) - r), np.searchsorted(ys, max(a[1], b[1]) + r, side="right")
        px, py = np.meshgrid(xs[i0:i1], ys[j0:j1])
        d = b - a
        t = np.clip(((px - a[0]) * d[0] + (py - a[1]) * d[1]) / max(float(d @ d), 1e-12), 0.0, 1.0)
        dist2 = (px - a[0] - t * d[0]) ** 2 + (py - a[1] - t * d[1]) ** 2
        mask[j0:j1, i0:i1] |= dist2 <= r * r
    gen = contourpy.contour_generator(xs, ys, mask.astype(np.float64), fill_type=contourpy.FillType.OuterOffset)
    points, offsets = gen.filled(0.5, 2.0)[:2]
    out = []
    for pts, offs in zip(points, offsets, strict=True):
        rings = []
        starts = [int(v) for v in np.asarray(offs)]
        for k, (s, e) in enumerate(zip(starts[:-1], starts[1:], strict=True)):
            ring = np.asarray(pts, dtype=np.float64)[s:e]
            if not np.array_equal(ring[0], ring[-1]):
                ring = np.vstack([ring, ring[:1]])
            outer_ccw = _signed_area(ring) > 0
            if (k == 0) != outer_ccw:  # outer counter-clockwise, holes clockwise (RFC 7946)
                ring = ring[::-1]
            rings.append(ring)
        out.append(rings)
    return out


def _lonlat(frame: LocalFrame, ring: FloatArray) -> list[list[float]]:
    return [[round(float(lon), 8), round(float(lat), 8)] for lon, lat in frame.to_wgs84_deg(ring)]


def _description(path: UavPathRecord, camera_fov_deg: float) -> str:
    agl_lo, agl_hi = float(np.min(path.alt_agl_m)), float(np.max(path.alt_agl_m))
    sw_lo, sw_hi = float(swath_m(agl_lo, camera_fov_deg)), float(swath_m(agl_hi, camera_fov_deg))
    sortie = "unknown" if path.sortie_time_s is None else f"{path.sortie_time_s:.0f} s"
    return (
        f"Altitude {agl_lo:.0f}-{agl_hi:.0f} m AGL; camera swath {sw_lo:.0f}-{sw_hi:.0f} m "
        f"(fov {camera_fov_deg:g} deg); length {path.length_m / 1000.0:.2f} km; sortie time {sortie}"
    )


def uav_features(path: UavPathRecord, colour: str, camera_fov_deg: float) -> list[dict[str, Any]]:
    """The route and swept-area ``Shape`` features of one UAV."""
    description = _description(path, camera_fov_deg)
    route = {
        "type": "Feature",
        "geometry": {
            "type": "LineString",
            "coordinates": [[float(lon), float(lat)] for lon, lat in zip(path.lon_deg, path.lat_deg, strict=True)],
        },
        "properties": {
            "class": "Shape",
            "title": f"UAV {path.uav_id}",
            "description": description,
            "stroke": colour,
            "stroke-width": 3,
            "stroke-opacity": 1,
            "pattern": "solid",
            "uav_id": path.uav_id,
        },
    }
    frame = frame_near(float(path.lon_deg[0]), float(path.lat_deg[0]))
    xy = frame.to_enu_m(path.lon_deg, path.lat_deg)
    keep = np.concatenate([[True], np.any(np.diff(xy, axis=0) != 0, axis=1)])
    xy, agl = xy[keep], path.alt_agl_m[keep]
    if len(xy) < 2:
        xy, agl = np.vstack([xy, xy]), np.concatenate([agl, agl])
    half = swath_m(np.minimum(agl[:-1], agl[1:]), camera_fov_deg) / 2.0
    polygons = [[_lonlat(frame, ring) for ring in rings] for rings in swept_polygons(xy, half)]
    geometry = (
        {"type": "Polygon", "coordinates": polygons[0]}
        if len(polygons) == 1
        else {"type": "MultiPolygon", "coordinates": polygons}
    )
    swept = {
        "type": "Feature",
        "geometry": geometry,
        "properties": {
            "class": "Shape",
            "title": f"UAV {path.uav_id} swept area",
            "description": description,
            "stroke": colour,
            "stroke-width": 1,
            "stroke-opacity": 1,
            "fill": colour,
            "fill-opacity": 0.15,
            "pattern": "solid",
            "uav_id": path.uav_id,
        },
    }
    return [route, swept]


def caltopo_document(plan: PlanDocument, camera_fov_deg: float) -> dict[str, Any]:
    """The CalTopo import of ``plan``: per UAV, in plan order, its route then its swept area."""
    features = []
    for i, path in enumerate(plan.uav_paths):
        features += uav_features(path, PALETTE[i % len(PALETTE)], camera_fov_deg)
    return {"type": "FeatureCollection", "features": features}
