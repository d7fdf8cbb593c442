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

from gcs.config.mission import MissionParams
from gcs.errors import MissionError
from gcs.geo.geodetic import LocalFrame
from gcs.mission.convert import ConvertedMission, convert_path
from gcs.mission.site import MissionSite
from gcs.mission.sortie import SortieLimits
from gcs.outputs.plan_geojson import PlanDocument, UavPathRecord

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
TERRAIN_FILE = "terrain.tif"
DEM_CONSISTENCY_TOL_M = 2.0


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
    sorties: Mapping[str, SortieLimits] | None = None,
) -> list[ConvertedMission]:
    """Convert every ``uav_path`` (or those named in ``only``) for its vehicle's autopilot flavour.

    ``autopilots`` maps uav_id to ``"px4"``/``"ardupilot"`` (a missing entry is an error naming the
    vehicle); the path's own ``speed_m_s`` (the cruise airspeed) is used, else ``speeds_m_s[uav_id]``.
    ``sorties[uav_id]`` is what that vehicle's sortie must fit (:mod:`gcs.mission.sortie`; a missing entry:
    no endurance limit, calm air). The first vehicle that fails raises; none is returned then.
    """
    records = doc.uav_paths if only is None else tuple(doc.uav(u) for u in only)
    out = []
    for record in records:
        if record.uav_id not in autopilots:
            raise MissionError(record.uav_id, "no autopilot flavour given for this vehicle")
        speed = record.speed_m_s or (speeds_m_s or {}).get(record.uav_id, 0.0)
        polyline = record_polyline(record, site.frame)
        check_dem_consistency(record, polyline, site)
        sortie = (sorties or {}).get(record.uav_id)
        out.append(convert_path(record.uav_id, polyline, site, params, autopilots[record.uav_id], speed, sortie))
    return out


def summary_document(missions: Sequence[ConvertedMission], plan_path: Path, site: MissionSite) -> dict[str, Any]:
    """The ``mission_summary.json`` document (keys documented in ``docs/missions.md``)."""
    total_km = sum(m.curve.total_length_m for m in missions) / 1000.0
    total_items = sum(len(m.vehicle_mission.mission) for m in missions)
    return {
        "format": "sar-gcs.mission.convert-summary.v1",
        "plan": str(plan_path),
        "dem_vertical_datum": site.shift.source_datum,
        "vehicle_vertical_datum": site.shift.target_datum,
        "vehicles": [m.report.as_dict() for m in missions],
        "total_mission_items": total_items,
        "total_path_length_m": round(total_km * 1000.0, 3),
        "items_per_km": round(total_items / total_km, 3) if total_km > 0 else None,
        "min_clearance_m": round(min(m.report.min_clearance_m for m in missions), 3) if missions else None,
    }
