"""Planned UAV paths -> MAVLink mission, geofence and rally items per vehicle (pure; no network).

One vehicle's mission, in order (``docs/missions.md`` has the full table):

- ArduPilot only: seq 0 is home (NAV_WAYPOINT, MAV_FRAME_GLOBAL_INT, ground height AMSL at the path's start),
  as MAVSDK's QGC importer and ArduPilot expect; the mission proper starts at seq 1, which is ``current``.
- NAV_TAKEOFF over home: the path's start, its vehicle's launch point (home is assumed to be there, on the
  ground), to the path's first height (or ``takeoff_alt_agl_m``). ArduCopter needs it to start AUTO from
  the ground; PX4 takes off with it as well.
- DO_CHANGE_SPEED (the cruise airspeed), then DO_SET_CAM_TRIGG_DIST when a trigger distance is configured.
- NAV_WAYPOINT for each chosen waypoint (:mod:`gcs.mission.waypoints`).
- DO_SET_CAM_TRIGG_DIST 0 (stop), then the landing at the path's end, its recovery point: NAV_LAND there,
  or NAV_RETURN_TO_LAUNCH when ``end_action = "rtl"`` and the recovery point is home (the path ends within
  ``lateral_tolerance_m`` of its start), where RTL lands at the same place.

Altitude frames: ``amsl`` -> MAV_FRAME_GLOBAL_INT (5), heights DEM + AGL shifted to the vehicles' datum;
``rel_home`` -> MAV_FRAME_GLOBAL_RELATIVE_ALT_INT (6), heights DEM + AGL - DEM(home) from the same DEM;
``terrain`` -> MAV_FRAME_GLOBAL_TERRAIN_ALT_INT (11), ArduPilot only and only when asked for (PX4 aborts
the upload with UNSUPPORTED_FRAME). DO_ commands and RTL use MAV_FRAME_MISSION (2), as PX4 requires.
ArduPilot items carry no NaN in any param (it rejects NaN in params 1-4 of most commands); PX4 gets NaN
yaw (param 4: "keep the current heading mode") on TAKEOFF, WAYPOINT and LAND.

Geofence (mission_type FENCE): the search area grown by ``fence_margin_m`` as one inclusion polygon (the
vertex count in param 1 of every vertex), each no-fly zone as an exclusion circle (radius in param 1).
Rally points (mission_type RALLY) are NAV_RALLY_POINT at a height relative to home. Fence and rally items
use frames 0 and 3, which is what MAVSDK's QGC importer produces for them, so a ``.plan`` round trip is exact.

Every produced mission passes :func:`gcs.mission.checks.check_vehicle_mission` before it is returned.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field

import numpy as np
from numpy.typing import NDArray

from gcs.config.fleet import AUTOPILOTS
from gcs.config.mission import ROUNDING_MARGIN_M, MissionParams
from gcs.errors import MissionError
from gcs.geo.geodetic import LocalFrame, deg_to_e7
from gcs.mission.checks import SPEED_TYPE_AIRSPEED, check_vehicle_mission
from gcs.mission.items import MavCmd, MavFrame, MissionType, RawItem, VehicleMission
from gcs.mission.site import MissionSite, leg_limits
from gcs.mission.sortie import SortieLimits
from gcs.mission.waypoints import ReferenceCurve, reference_curve, select_waypoints

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

NAV_FRAME = {"amsl": MavFrame.GLOBAL_INT, "rel_home": MavFrame.GLOBAL_RELATIVE_ALT_INT,
             "terrain": MavFrame.GLOBAL_TERRAIN_ALT_INT}  # fmt: skip
FENCE_FRAME = MavFrame.GLOBAL
RALLY_FRAME = MavFrame.GLOBAL_RELATIVE_ALT
Z_DECIMALS = 2  # heights rounded to cm, as ArduPilot stores them


@dataclass(frozen=True, slots=True)
class MissionReport:
    """Figures for one converted vehicle; ``as_dict`` is the summary JSON entry (``docs/missions.md``)."""

    uav_id: str
    autopilot: str
    alt_frame: str
    mission_items: int
    fence_items: int
    rally_items: int
    waypoints: int
    path_length_m: float
    items_per_km: float
    waypoints_per_km: float
    min_clearance_m: float
    max_alt_agl_m: float
    max_lateral_error_m: float
    max_vertical_error_m: float
    max_height_adjustment_m: float
    rtl_min_clearance_m: float | None
    home_lat_deg: float
    home_lon_deg: float
    home_alt_amsl_m: float
    sortie_time_s: float
    endurance_s: float | None
    reserve_s: float | None
    wind_m_s: float
    wind_from_deg: float

    def as_dict(self) -> dict[str, object]:
        """Metres and rates to 1 mm / 0.001, degrees to 1e-8 (about 1 mm)."""
        return {
            k: (round(v, 8 if k.endswith("_deg") else 3) if isinstance(v, float) else v)
            for k, v in asdict(self).items()
        }


@dataclass(frozen=True)
class ConvertedMission:
    """One vehicle's items and how they were derived."""

    uav_id: str
    autopilot: str
    params: MissionParams
    vehicle_mission: VehicleMission
    curve: ReferenceCurve
    waypoint_indices: IntArray
    home_enu_m: FloatArray
    home_alt_amsl_m: float
    speed_m_s: float
    report: MissionReport = field(repr=False)


@dataclass(frozen=True, slots=True)
class _NavPoint:
    command: MavCmd
    position_enu_m: FloatArray
    z: float


def convert_path(
    uav_id: str,
    polyline_agl: FloatArray,
    site: MissionSite,
    params: MissionParams,
    autopilot: str,
    speed_m_s: float,
    sortie: SortieLimits | None = None,
) -> ConvertedMission:
    """Turn one planned ``(n, 3)`` ``[x_enu_m, y_enu_m, alt_agl_m]`` path into checked items for ``autopilot``.

    ``speed_m_s`` is the cruise airspeed; ``sortie`` the endurance, reserve, airframe limits and wind the
    sortie must fit (default: none, calm air; the air time is measured either way).

    Raises :class:`MissionError` naming ``uav_id`` for an unknown autopilot flavour, a terrain frame on PX4,
    a path that is not finite, leaves the DEM, enters a no-fly zone or cannot keep the limits, and for any
    final-check failure of the produced items (:class:`gcs.errors.SortieError` for a sortie that does not fit).
    """

    if autopilot not in AUTOPILOTS:
        raise MissionError(uav_id, f"unknown autopilot flavour {autopilot!r} (known: {list(AUTOPILOTS)})")
    if params.alt_frame == "terrain" and autopilot == "px4":
        raise MissionError(uav_id, "alt_frame 'terrain' is ArduPilot only: PX4 rejects terrain frames")
    if not (math.isfinite(speed_m_s) and speed_m_s > 0):
        raise MissionError(uav_id, f"speed must be > 0 m/s, got {speed_m_s!r} m/s")
    follows = params.alt_frame == "terrain"
    search = leg_limits(params, site.keep_out_circles_m, follows, ROUNDING_MARGIN_M)
    curve = reference_curve(polyline_agl, site.terrain, search, uav_id, planned_slack_m=ROUNDING_MARGIN_M)
    indices = select_waypoints(curve, site.terrain, search, uav_id)
    home = curve.positions_enu_m[0]
    home_ground_m = float(curve.terrain_amsl_m[0])
    home_amsl_m = float(site.vehicle_amsl_m(home[None, :], np.array([home_ground_m]))[0])
    mission = _mission_items(uav_id, curve, indices, site, params, autopilot, speed_m_s, home_amsl_m)
    fence = _fence_items(site, params) if params.fence else ()
    rally = _rally_items(uav_id, site, params, home_ground_m)
    vm = VehicleMission(uav_id, mission, fence, rally)
    sortie = sortie or SortieLimits()
    stats = check_vehicle_mission(vm, autopilot, params, site, curve, sortie)
    lonlat = site.frame.to_wgs84_deg(home[None, :])[0]
    km = curve.total_length_m / 1000.0
    report = MissionReport(
        uav_id=uav_id,
        autopilot=autopilot,
        alt_frame=params.alt_frame,
        mission_items=len(mission),
        fence_items=len(fence),
        rally_items=len(rally),
        waypoints=stats.waypoints,
        path_length_m=curve.total_length_m,
        items_per_km=len(mission) / km,
        waypoints_per_km=stats.waypoints / km,
        min_clearance_m=stats.min_clearance_m,
        max_alt_agl_m=stats.max_alt_agl_m,
        max_lateral_error_m=stats.max_lateral_error_m,
        max_vertical_error_m=stats.max_vertical_error_m,
        max_height_adjustment_m=float(np.abs(curve.lift_m).max()),
        rtl_min_clearance_m=stats.rtl_min_clearance_m,
        home_lat_deg=float(lonlat[1]),
        home_lon_deg=float(lonlat[0]),
        home_alt_amsl_m=home_amsl_m,
        sortie_time_s=stats.sortie.sortie_time_s,
        endurance_s=sortie.endurance_s if math.isfinite(sortie.endurance_s) else None,
        reserve_s=sortie.reserve_s if math.isfinite(sortie.endurance_s) else None,
        wind_m_s=sortie.wind.speed_m_s,
        wind_from_deg=sortie.wind.from_deg,
    )
    logger.info(
        "uav %s (%s): %d mission items, %d waypoints over %.0f m (%.1f items/km), min clearance %.1f m, "
        "sortie %.0f s of %.0f s",
        uav_id, autopilot, len(mission), stats.waypoints, curve.total_length_m, report.items_per_km,
        stats.min_clearance_m, stats.sortie.sortie_time_s, sortie.air_time_budget_s,
    )  # fmt: skip
    return ConvertedMission(uav_id, autopilot, params, vm, curve, indices, home.copy(), home_amsl_m, speed_m_s, report)


def ends_with_rtl(curve: ReferenceCurve, params: MissionParams) -> bool:
    """Whether the mission ends with RTL: ``end_action = "rtl"`` and the path ends at home (within the
    lateral tolerance of its start), so that RTL lands at the recovery point; otherwise it lands there."""
    pos = curve.positions_enu_m
    return params.end_action == "rtl" and float(np.linalg.norm(pos[-1] - pos[0])) <= params.lateral_tolerance_m


def _nav_points(
    curve: ReferenceCurve, indices: IntArray, site: MissionSite, params: MissionParams, home_ground_m: float
) -> list[_NavPoint]:
    """TAKEOFF, the waypoints and (unless RTL ends it) LAND, with ``z`` in the mission's altitude frame."""
    pos = curve.positions_enu_m
    start_agl = float(curve.alt_amsl_m[0] - curve.terrain_amsl_m[0])
    takeoff_agl = params.takeoff_alt_agl_m or start_agl
    wp = indices[1:] if params.takeoff_alt_agl_m == 0 else indices
    amsl_dem = curve.alt_amsl_m[wp]
    if params.alt_frame == "amsl":
        z = site.vehicle_amsl_m(pos[wp], amsl_dem)
        z_takeoff = float(site.vehicle_amsl_m(pos[:1], np.array([home_ground_m + takeoff_agl]))[0])
        z_land = float(site.vehicle_amsl_m(pos[-1:], curve.terrain_amsl_m[-1:])[0])
    elif params.alt_frame == "rel_home":
        z = amsl_dem - home_ground_m
        z_takeoff, z_land = takeoff_agl, float(curve.terrain_amsl_m[-1] - home_ground_m)
    else:
        z = curve.alt_agl_m[wp]
        z_takeoff, z_land = takeoff_agl, 0.0
    points = [_NavPoint(MavCmd.NAV_TAKEOFF, pos[0], z_takeoff)]
    points += [_NavPoint(MavCmd.NAV_WAYPOINT, pos[k], float(h)) for k, h in zip(wp, z, strict=True)]
    if not ends_with_rtl(curve, params):
        points.append(_NavPoint(MavCmd.NAV_LAND, pos[-1], z_land))
    return points


def _raw(
    command: int,
    frame: int,
    params: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
    x: int = 0,
    y: int = 0,
    z: float = 0.0,
    mission_type: int = MissionType.MISSION,
    autocontinue: int = 1,
) -> RawItem:
    p1, p2, p3, p4 = (float(v) for v in params)
    return RawItem(-1, int(frame), int(command), 0, autocontinue, p1, p2, p3, p4, int(x), int(y), float(z),
                   int(mission_type))  # fmt: skip


def _located(frame: LocalFrame, point_enu_m: FloatArray) -> tuple[int, int]:
    lon, lat = frame.to_wgs84_deg(point_enu_m[None, :])[0]
    return int(deg_to_e7(lat)), int(deg_to_e7(lon))


def _mission_items(
    uav_id: str,
    curve: ReferenceCurve,
    indices: IntArray,
    site: MissionSite,
    params: MissionParams,
    autopilot: str,
    speed_m_s: float,
    home_amsl_m: float,
) -> tuple[RawItem, ...]:
    ardupilot = autopilot == "ardupilot"
    yaw = 0.0 if ardupilot else math.nan  # NaN: keep the heading mode (PX4); ArduPilot takes no NaN
    nav_frame = NAV_FRAME[params.alt_frame]
    home_ground_m = float(curve.terrain_amsl_m[0])
    items: list[RawItem] = []
    if ardupilot:
        x, y = _located(site.frame, curve.positions_enu_m[0])
        items.append(_raw(MavCmd.NAV_WAYPOINT, MavFrame.GLOBAL_INT, x=x, y=y, z=round(home_amsl_m, Z_DECIMALS)))
    first = len(items)
    cam = params.camera_trigger_distance_m
    for point in _nav_points(curve, indices, site, params, home_ground_m):
        x, y = _located(site.frame, point.position_enu_m)
        z = round(point.z, Z_DECIMALS)
        if point.command == MavCmd.NAV_TAKEOFF:
            # Terrain frame: take off relative to home, which is on the ground there (same height above it).
            frame = MavFrame.GLOBAL_RELATIVE_ALT_INT if params.alt_frame == "terrain" else nav_frame
            items.append(_raw(MavCmd.NAV_TAKEOFF, frame, (0.0, 0.0, 0.0, yaw), x, y, z))
            items.append(_raw(MavCmd.DO_CHANGE_SPEED, MavFrame.MISSION, (SPEED_TYPE_AIRSPEED, speed_m_s, -1.0, 0.0)))
            if cam > 0:
                items.append(_raw(MavCmd.DO_SET_CAM_TRIGG_DIST, MavFrame.MISSION, (cam, 0.0, 1.0, 0.0)))
        elif point.command == MavCmd.NAV_WAYPOINT:
            items.append(_raw(MavCmd.NAV_WAYPOINT, nav_frame, (0.0, params.acceptance_radius_m, 0.0, yaw), x, y, z))
        else:
            if cam > 0:
                items.append(_raw(MavCmd.DO_SET_CAM_TRIGG_DIST, MavFrame.MISSION))
            items.append(_raw(MavCmd.NAV_LAND, nav_frame, (0.0, 0.0, 0.0, yaw), x, y, z))
    if ends_with_rtl(curve, params):
        if cam > 0:
            items.append(_raw(MavCmd.DO_SET_CAM_TRIGG_DIST, MavFrame.MISSION))
        items.append(_raw(MavCmd.NAV_RETURN_TO_LAUNCH, MavFrame.MISSION))
    return _sequence(items, current=first)


def _sequence(items: Sequence[RawItem], current: int) -> tuple[RawItem, ...]:
    """Number ``items`` 0..n-1 and mark exactly item ``current`` as the current one."""
    out = []
    for seq, it in enumerate(items):
        out.append(
            RawItem(
                seq,
                it.frame,
                it.command,
                int(seq == current),
                it.autocontinue,
                it.param1,
                it.param2,
                it.param3,
                it.param4,
                it.x,
                it.y,
                it.z,
                it.mission_type,
            )  # fmt: skip
        )
    return tuple(out)


def _fence_items(site: MissionSite, params: MissionParams) -> tuple[RawItem, ...]:
    polygon = site.fence_polygon_enu_m(params.fence_margin_m)
    items = []
    for vertex in polygon:
        x, y = _located(site.frame, vertex)
        items.append(_raw(MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, FENCE_FRAME, (float(len(polygon)), 0, 0, 0),
                          x, y, mission_type=MissionType.FENCE, autocontinue=0))  # fmt: skip
    for zone in site.no_fly_zones:
        x, y = _located(site.frame, zone.centre_enu_m)
        items.append(_raw(MavCmd.NAV_FENCE_CIRCLE_EXCLUSION, FENCE_FRAME, (float(zone.radius_m), 0, 0, 0),
                          x, y, mission_type=MissionType.FENCE, autocontinue=0))  # fmt: skip
    return _sequence(items, current=0)


def _rally_items(uav_id: str, site: MissionSite, params: MissionParams, home_ground_m: float) -> tuple[RawItem, ...]:
    if not params.rally_points_lat_lon_deg:
        return ()
    lat = np.array([p[0] for p in params.rally_points_lat_lon_deg])
    lon = np.array([p[1] for p in params.rally_points_lat_lon_deg])
    points = site.frame.to_enu_m(lon, lat)
    inside = site.terrain.grid.contains(points)
    if not np.all(inside):
        k = int(np.argmin(inside))
        raise MissionError(uav_id, f"rally point {k} [{lat[k]}, {lon[k]}] deg lies outside the DEM")
    z = site.terrain.elevation_at(points) + params.rally_alt_agl_m - home_ground_m
    items = [
        _raw(
            MavCmd.NAV_RALLY_POINT,
            RALLY_FRAME,
            x=int(deg_to_e7(la)),
            y=int(deg_to_e7(lo)),
            z=round(float(h), Z_DECIMALS),
            mission_type=MissionType.RALLY,
            autocontinue=0,
        )  # fmt: skip
        for la, lo, h in zip(lat, lon, z, strict=True)
    ]
    return _sequence(items, current=0)
