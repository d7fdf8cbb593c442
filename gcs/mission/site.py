"""What every vehicle's mission conversion shares (:class:`MissionSite`), and the one place it is built.

The site is the plan's local frame (origin ``origin_lat_deg``/``origin_lon_deg`` of ``plan.geojson``), the
DEM the plan was made on, the shift from the DEM's vertical datum to the one the vehicles call AMSL, and the
plan's no-fly zones. ``sar-gcs mission``/``upload`` (``terrain.tif`` beside the plan) and the daemon (the
terrain stored with the plan) both build it with :func:`build_site`.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gcs.config.mission import MissionParams
from gcs.errors import DemError
from gcs.geo.dem import read_dem_native
from gcs.geo.frames import frame_at
from gcs.geo.geodetic import LocalFrame, VerticalShift, use_geoid_grid_dir, vertical_shift
from gcs.mission.waypoints import LegLimits
from gcs.outputs.plan_geojson import PlanDocument, PlanFormatError, read_plan
from planner.errors import InvalidScenarioError
from planner.scenario import GeoOrigin, NoFlyZone
from planner.terrain import Terrain

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
TERRAIN_FILE = "terrain.tif"
TerrainSource = Callable[[LocalFrame, str], Terrain]  # (plan frame, the plan's vertical datum) -> DEM


@dataclass(frozen=True)
class MissionSite:
    """What every vehicle's conversion shares: the incident frame, its DEM, the datum shift and zones.

    shift: DEM heights -> the heights the vehicles call AMSL (:func:`gcs.geo.geodetic.vertical_shift`).
    area_enu_m: ``(n, 2)`` search area polygon the inclusion fence is grown from; the DEM's extent by default.
    """

    frame: LocalFrame
    terrain: Terrain
    shift: VerticalShift
    no_fly_zones: tuple[NoFlyZone, ...] = ()
    area_enu_m: FloatArray | None = None

    @property
    def keep_out_circles_m(self) -> FloatArray:
        rows = [[z.centre_enu_m[0], z.centre_enu_m[1], z.radius_m] for z in self.no_fly_zones]
        return np.asarray(rows, dtype=np.float64).reshape(-1, 3)

    def fence_polygon_enu_m(self, margin_m: float) -> FloatArray:
        """``(4, 2)`` inclusion rectangle around the area, clockwise (SW, NW, NE, SE) as QGC draws fences."""
        if self.area_enu_m is not None:
            x0, y0 = np.min(self.area_enu_m, axis=0)
            x1, y1 = np.max(self.area_enu_m, axis=0)
        else:
            x0, x1, y0, y1 = self.terrain.grid.extent_m
        x0, y0, x1, y1 = x0 - margin_m, y0 - margin_m, x1 + margin_m, y1 + margin_m
        return np.array([[x0, y0], [x0, y1], [x1, y1], [x1, y0]], dtype=np.float64)

    def vehicle_amsl_m(self, points_enu_m: FloatArray, alt_dem_amsl_m: FloatArray) -> FloatArray:
        """Heights in the vehicles' AMSL datum for points at ``alt_dem_amsl_m`` in the DEM's datum."""
        lonlat = self.frame.to_wgs84_deg(points_enu_m)
        return self.shift.apply(lonlat[:, 0], lonlat[:, 1], alt_dem_amsl_m)


def leg_limits(
    params: MissionParams, keep_out_circles_m: FloatArray, follows_terrain: bool, margin_m: float = 0.0
) -> LegLimits:
    """The limits each leg must meet, optionally tightened by ``margin_m`` on every side."""
    return LegLimits(
        lateral_tolerance_m=params.lateral_tolerance_m - margin_m,
        vertical_tolerance_m=params.vertical_tolerance_m - margin_m,
        min_clearance_m=params.min_clearance_m + margin_m,
        max_alt_agl_m=params.max_alt_agl_m - margin_m,
        keep_out_circles_m=keep_out_circles_m,
        follows_terrain=follows_terrain,
    )


def build_site(doc: PlanDocument, params: MissionParams, terrain: TerrainSource) -> MissionSite:
    """The conversion site of ``doc``: its frame, ``terrain(frame, vertical_datum)``, the datum shift
    and its no-fly zones."""
    props = doc.properties
    for key in ("origin_lat_deg", "origin_lon_deg", "vertical_datum"):
        if key not in props:
            raise PlanFormatError(f"plan properties lack {key!r} (needed to place the DEM and set heights)")
    try:
        frame = frame_at(GeoOrigin(float(props["origin_lat_deg"]), float(props["origin_lon_deg"])))
    except (InvalidScenarioError, TypeError, ValueError) as err:
        raise PlanFormatError(f"plan origin is invalid: {err}") from None
    datum = str(props["vertical_datum"])
    dem = terrain(frame, datum)
    use_geoid_grid_dir(params.geoid_grid_dir)
    shift = vertical_shift(datum, params.vehicle_vertical_datum)
    if shift.note:
        logger.info("heights: %s", shift.note)
    return MissionSite(frame, dem, shift, no_fly_zones(doc, frame))


def load_site(plan_path: Path, params: MissionParams) -> tuple[PlanDocument, MissionSite]:
    """Read ``plan_path`` and build its site over the ``terrain.tif`` beside it."""
    doc = read_plan(plan_path)
    terrain_path = plan_path.parent / TERRAIN_FILE

    def beside(frame: LocalFrame, datum: str) -> Terrain:
        if not terrain_path.is_file():
            raise DemError(f"no {TERRAIN_FILE} beside {str(plan_path)!r}: the DEM the plan was made on is needed")
        return read_dem_native(terrain_path, frame, datum)

    return doc, build_site(doc, params, beside)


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
