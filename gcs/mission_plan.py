"""From a planner output directory (``plan.geojson`` + ``terrain.tif``) to converted vehicle missions.

The terrain for conversion is ``terrain.tif`` beside ``plan.geojson`` (the DEM the planner planned on,
metres in the plan's ``vertical_datum``), read onto a grid of its own extent in the plan's local frame
(origin ``origin_lat_deg``/``origin_lon_deg``). Each ``uav_path``'s vertices become the planned curve
``[x_enu_m, y_enu_m, alt_agl_m]``; its ``alt_amsl_m`` must agree with ``terrain.tif`` + ``alt_agl_m``
within :data:`DEM_CONSISTENCY_TOL_M`, which catches a wrong or re-projected DEM and a datum mix-up.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gcs.dem import read_dem_native
from gcs.errors import DemError, MissionError
from gcs.geodetic import LocalFrame, use_geoid_grid_dir, vertical_shift
from gcs.mission import ConvertedMission, MissionParams, MissionSite, convert_path
from gcs.plan_io import PlanDocument, PlanFormatError, UavPathRecord, read_plan
from planner.errors import InvalidScenarioError
from planner.scenario import GeoOrigin, NoFlyZone

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
TERRAIN_FILE = "terrain.tif"
DEM_CONSISTENCY_TOL_M = 2.0


def load_site(plan_path: Path, params: MissionParams) -> tuple[PlanDocument, MissionSite]:
    """Read ``plan_path`` and the ``terrain.tif`` beside it; build the shared conversion context."""
    doc = read_plan(plan_path)
    props = doc.properties
    for key in ("origin_lat_deg", "origin_lon_deg", "vertical_datum"):
        if key not in props:
            raise PlanFormatError(f"plan properties lack {key!r} (needed to place the DEM and set heights)")
    try:
        frame = LocalFrame(GeoOrigin(float(props["origin_lat_deg"]), float(props["origin_lon_deg"])))
    except (InvalidScenarioError, TypeError, ValueError) as err:
        raise PlanFormatError(f"plan origin is invalid: {err}") from None
    terrain_path = plan_path.parent / TERRAIN_FILE
    if not terrain_path.is_file():
        raise DemError(f"no {TERRAIN_FILE} beside {str(plan_path)!r}: the DEM the plan was made on is needed")
    datum = str(props["vertical_datum"])
    terrain = read_dem_native(terrain_path, frame, datum)
    use_geoid_grid_dir(params.geoid_grid_dir)
    shift = vertical_shift(datum, params.vehicle_vertical_datum)
    if shift.note:
        logger.info("heights: %s", shift.note)
    return doc, MissionSite(frame, terrain, shift, no_fly_zones(doc, frame))


def no_fly_zones(doc: PlanDocument, frame: LocalFrame) -> tuple[NoFlyZone, ...]:
    """The plan's ``no_fly`` features (Point + ``radius_m``) in the local frame."""
    zones = []
    for i, feature in enumerate(doc.geojson.get("features", [])):
        if not isinstance(feature, dict):
            continue
        props = feature.get("properties") or {}
        if props.get("kind") != "no_fly":
            continue
        coords: Any = (feature.get("geometry") or {}).get("coordinates")
        try:
            lon, lat = float(coords[0]), float(coords[1])
            centre = frame.to_enu_m(lon, lat)[0]
            zones.append(NoFlyZone(str(props.get("zone_id", f"zone{i}")), centre, float(props["radius_m"])))
        except (TypeError, ValueError, KeyError, IndexError, InvalidScenarioError) as err:
            raise PlanFormatError(f"features[{i}] (no_fly): needs Point [lon, lat] and radius_m > 0: {err}") from None
    return tuple(zones)


def record_polyline(record: UavPathRecord, frame: LocalFrame) -> FloatArray:
    """``(n, 3)`` ``[x_enu_m, y_enu_m, alt_agl_m]`` of a ``uav_path`` record."""
    return np.column_stack([frame.to_enu_m(record.lon_deg, record.lat_deg), record.alt_agl_m])


def check_dem_consistency(record: UavPathRecord, polyline: FloatArray, site: MissionSite) -> None:
    """The plan's AMSL heights must be ``terrain.tif`` + AGL (where the path lies on the DEM)."""
    inside = site.terrain.grid.contains(polyline[:, :2])
    if not np.any(inside):
        return  # the conversion reports the path outside the DEM
    expected = site.terrain.elevation_at(polyline[inside, :2]) + record.alt_agl_m[inside]
    diff = np.abs(record.alt_amsl_m[inside] - expected)
    if float(diff.max()) > DEM_CONSISTENCY_TOL_M:
        k = int(np.argmax(diff))
        raise MissionError(
            record.uav_id,
            f"plan alt_amsl_m disagrees with {TERRAIN_FILE} + alt_agl_m by {diff[k]:.2f} m (more than "
            f"{DEM_CONSISTENCY_TOL_M} m): the DEM is not the one the plan was made on, or datums differ",
        )


def convert_plan(
    doc: PlanDocument,
    site: MissionSite,
    params: MissionParams,
    autopilots: Mapping[str, str],
    speeds_m_s: Mapping[str, float] | None = None,
    only: Sequence[str] | None = None,
) -> list[ConvertedMission]:
    """Convert every ``uav_path`` (or those named in ``only``) for its vehicle's autopilot flavour.

    ``autopilots`` maps uav_id to ``"px4"``/``"ardupilot"`` (a missing entry is an error naming the
    vehicle); the path's own ``speed_m_s`` is used, else ``speeds_m_s[uav_id]``.
    """
    records = doc.uav_paths if only is None else tuple(doc.uav(u) for u in only)
    out = []
    for record in records:
        if record.uav_id not in autopilots:
            raise MissionError(record.uav_id, "no autopilot flavour given for this vehicle")
        speed = record.speed_m_s or (speeds_m_s or {}).get(record.uav_id, 0.0)
        polyline = record_polyline(record, site.frame)
        check_dem_consistency(record, polyline, site)
        out.append(convert_path(record.uav_id, polyline, site, params, autopilots[record.uav_id], speed))
    return out


def summary_document(missions: Sequence[ConvertedMission], plan_path: Path, site: MissionSite) -> dict[str, Any]:
    """The ``mission_summary.json`` document (keys documented in ``docs/missions.md``)."""
    total_km = sum(m.curve.total_length_m for m in missions) / 1000.0
    total_items = sum(len(m.vehicle_mission.mission) for m in missions)
    return {
        "format": "sar-gcs.mission-summary.v1",
        "plan": str(plan_path),
        "dem_vertical_datum": site.shift.source_datum,
        "vehicle_vertical_datum": site.shift.target_datum,
        "vehicles": [m.report.as_dict() for m in missions],
        "total_mission_items": total_items,
        "total_path_length_m": round(total_km * 1000.0, 3),
        "items_per_km": round(total_items / total_km, 3) if total_km > 0 else None,
        "min_clearance_m": round(min(m.report.min_clearance_m for m in missions), 3) if missions else None,
    }
