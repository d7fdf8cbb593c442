"""Final-output safety checks on a vehicle's produced items (never on what the converter meant to produce).

:func:`check_vehicle_mission` decodes the items themselves (degE7 positions, heights in each item's frame)
and checks:

- structure: contiguous seq per mission type, the right ``mission_type`` on each item, exactly one
  ``current`` mission item, finite values, latitude/longitude in range;
- flavour rules: PX4 never gets a terrain frame, NAV items use global frames and DO_/RTL items
  MAV_FRAME_MISSION; ArduPilot has home at seq 0, no NaN or inf in params 1-4, and a terrain frame only
  when the mission's altitude frame is ``terrain``;
- every flown leg (take-off point, waypoints, landing point), sampled every quarter DEM cell: inside the DEM,
  at least ``min_clearance_m`` and at most ``max_alt_agl_m`` above it, within ``lateral_tolerance_m`` of the
  planned curve, not crossing a no-fly or exclusion circle, inside the inclusion fence;
- the mission starts at the planned path's start (its launch point, where ArduPilot's home is) with
  NAV_TAKEOFF and ends at its end (the recovery point) with NAV_LAND there, or with NAV_RETURN_TO_LAUNCH when
  the recovery point is home (within ``lateral_tolerance_m``);
- the sortie, timed along the items (:func:`check_sortie`): the takeoff climb, every leg at the airspeed the
  mission sets (DO_CHANGE_SPEED) in the wind, with a multirotor's vertical slow-down, the RTL climb and
  return when there is one, and the landing descent, all through :func:`planner.flight.sortie_timing`, must
  fit the endurance less its reserve; a fixed-wing aircraft (``min_turn_radius_m > 0``) must not need a
  climb or descent faster than its limits;
- fence: every polygon vertex carries its polygon's vertex count (>= 3), circles a positive radius, home is
  inside the inclusion polygon and outside every exclusion circle; rally points inside the fence;
- the RTL return leg (straight to home at ``max(current height, home + rtl_alt_rel_home_m)``) clears the
  terrain by ``min_clearance_m``.

Any failure raises :class:`MissionError` naming the vehicle and, where there is one, the item's seq.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gcs.config.fleet import AUTOPILOTS
from gcs.config.mission import MissionParams
from gcs.errors import MissionError, SortieError
from gcs.geo.geodetic import e7_to_deg
from gcs.mission.items import MavCmd, MavFrame, MissionType, RawItem, VehicleMission
from gcs.mission.site import MissionSite, leg_limits
from gcs.mission.sortie import SortieLimits
from gcs.mission.waypoints import LegLimits, ReferenceCurve, keep_out_clearance_m, leg_profile, point_segment_distance
from planner.flight import required_rates_m_s, sortie_timing
from planner.geometry import points_in_polygon

FloatArray = NDArray[np.float64]

NAV_COMMANDS = {MavCmd.NAV_WAYPOINT, MavCmd.NAV_TAKEOFF, MavCmd.NAV_LAND}
MISSION_FRAME_COMMANDS = {MavCmd.DO_CHANGE_SPEED, MavCmd.DO_SET_CAM_TRIGG_DIST, MavCmd.NAV_RETURN_TO_LAUNCH}
POSITIONAL = NAV_COMMANDS | {MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION, MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
                             MavCmd.NAV_FENCE_CIRCLE_INCLUSION, MavCmd.NAV_FENCE_CIRCLE_EXCLUSION,
                             MavCmd.NAV_RALLY_POINT}  # fmt: skip
AMSL_FRAMES = {MavFrame.GLOBAL, MavFrame.GLOBAL_INT}
REL_HOME_FRAMES = {MavFrame.GLOBAL_RELATIVE_ALT, MavFrame.GLOBAL_RELATIVE_ALT_INT}
TERRAIN_FRAMES = {MavFrame.GLOBAL_TERRAIN_ALT, MavFrame.GLOBAL_TERRAIN_ALT_INT}
ON_CURVE_M = 0.05  # a waypoint this close to a curve sample is taken to be that sample (degE7 rounding)
SPEED_TYPE_AIRSPEED = 0.0  # DO_CHANGE_SPEED param1: SPEED_TYPE_AIRSPEED
_STILL_M = 1e-6  # a leg this short is flown on the spot (a climb or descent over one point)


@dataclass(frozen=True, slots=True)
class SortieStats:
    """The sortie as timed along the items: ``sortie_time_s`` = ``takeoff_s + path_s + landing_s`` (the RTL
    climb and return leg, when there is one, are in ``path_s``), at ``airspeed_m_s``; the fastest climb and
    descent the legs need (m/s, for a multirotor they are at most its limits since it slows down)."""

    sortie_time_s: float
    takeoff_s: float
    path_s: float
    landing_s: float
    airspeed_m_s: float
    max_climb_m_s: float
    max_descent_m_s: float


@dataclass(frozen=True, slots=True)
class LegStats:
    """What the checks measured on the flown legs."""

    waypoints: int
    min_clearance_m: float
    max_alt_agl_m: float
    max_lateral_error_m: float
    max_vertical_error_m: float
    rtl_min_clearance_m: float | None
    sortie: SortieStats


@dataclass(frozen=True, slots=True)
class Flown:
    """Points the vehicle flies through, in order: ``(k, 2)`` positions, AMSL (DEM datum) and AGL heights."""

    seq: list[int]
    positions_enu_m: FloatArray
    alt_amsl_m: FloatArray
    alt_agl_m: FloatArray
    follows_terrain: list[bool]
    home_enu_m: FloatArray
    home_ground_m: float


def check_vehicle_mission(
    vm: VehicleMission,
    autopilot: str,
    params: MissionParams,
    site: MissionSite,
    curve: ReferenceCurve,
    sortie: SortieLimits | None = None,
) -> LegStats:
    """Check ``vm`` as described in the module docstring; return the measured figures. ``sortie`` holds the
    vehicle's endurance, reserve, airframe limits and the wind (default: no endurance limit, calm air, a
    multirotor's limits: the air time is still measured)."""
    uav = vm.uav_id
    if autopilot not in AUTOPILOTS:
        raise MissionError(uav, f"unknown autopilot flavour {autopilot!r} (known: {list(AUTOPILOTS)})")
    check_structure(vm, autopilot, params.alt_frame)
    flown = decode_flown(vm, autopilot, site)
    limits = leg_limits(params, site.keep_out_circles_m, params.alt_frame == "terrain")
    fence_poly, circles = _decode_fence(vm, site)
    stats, samples = _check_legs(uav, flown, curve, site, limits, circles)
    _check_fence(uav, flown, samples, fence_poly, circles, vm, site)
    _check_launch_and_recovery(vm, flown, params)
    rtl = None
    if vm.mission[-1].command == MavCmd.NAV_RETURN_TO_LAUNCH:
        rtl = _check_rtl(uav, flown, site, params, vm.mission[-1].seq)
    timed = check_sortie(vm, flown, params, sortie or SortieLimits())
    return LegStats(len(flown.seq) - 1, *stats, rtl, timed)


def check_structure(vm: VehicleMission, autopilot: str, alt_frame: str) -> None:
    """Sequence, type, ``current`` and value rules for every item, plus the flavour's frame rules."""
    uav = vm.uav_id
    if not vm.mission:
        raise MissionError(uav, "mission has no items")
    for name, items, kind in (("mission", vm.mission, MissionType.MISSION), ("fence", vm.fence, MissionType.FENCE),
                              ("rally", vm.rally, MissionType.RALLY)):  # fmt: skip
        for k, it in enumerate(items):
            if it.seq != k:
                raise MissionError(uav, f"{name} items must have seq 0..{len(items) - 1} in order, got {it.seq}", k)
            if it.mission_type != kind:
                raise MissionError(uav, f"{name} item has mission_type {it.mission_type}, expected {kind}", it.seq)
            _check_values(uav, it, autopilot)
    current = [it.seq for it in vm.mission if it.current]
    if len(current) != 1:
        raise MissionError(uav, f"mission must have exactly one current item, got {len(current)} ({current})")
    if autopilot == "px4":
        _check_px4_frames(uav, vm.mission)
    else:
        _check_ardupilot(uav, vm.mission, alt_frame)


def _check_values(uav: str, it: RawItem, autopilot: str) -> None:
    params = (it.param1, it.param2, it.param3, it.param4)
    for k, value in enumerate(params, start=1):
        nan_ok = autopilot == "px4" and k == 4 and it.command in NAV_COMMANDS
        if math.isinf(value) or (math.isnan(value) and not nan_ok):
            raise MissionError(uav, f"param{k} is {value} (command {it.command})", it.seq)
    if not math.isfinite(it.z):
        raise MissionError(uav, f"altitude z is {it.z} (command {it.command})", it.seq)
    if it.command in POSITIONAL and not (abs(it.x) <= 900_000_000 and abs(it.y) <= 1_800_000_000):
        raise MissionError(uav, f"latitude/longitude out of range: x={it.x}, y={it.y} degE7", it.seq)


def _check_px4_frames(uav: str, items: tuple[RawItem, ...]) -> None:
    for it in items:
        if it.frame in TERRAIN_FRAMES:
            raise MissionError(uav, f"PX4 rejects terrain frame {it.frame} (UNSUPPORTED_FRAME)", it.seq)
        if it.command in NAV_COMMANDS and it.frame not in AMSL_FRAMES | REL_HOME_FRAMES:
            raise MissionError(uav, f"NAV command {it.command} needs a global frame, got {it.frame}", it.seq)
        if it.command in MISSION_FRAME_COMMANDS and it.frame != MavFrame.MISSION:
            raise MissionError(uav, f"PX4 needs MAV_FRAME_MISSION for command {it.command}, got {it.frame}", it.seq)


def _check_ardupilot(uav: str, items: tuple[RawItem, ...], alt_frame: str) -> None:
    home = items[0]
    if home.command != MavCmd.NAV_WAYPOINT or home.frame not in AMSL_FRAMES:
        raise MissionError(uav, "ArduPilot seq 0 must be home (NAV_WAYPOINT in an AMSL frame)", 0)
    for it in items:
        if it.frame in TERRAIN_FRAMES and alt_frame != "terrain":
            raise MissionError(uav, f"terrain frame {it.frame} used but mission.alt_frame is {alt_frame!r}", it.seq)


def _positions(site: MissionSite, items: list[RawItem]) -> FloatArray:
    lat = e7_to_deg([it.x for it in items])
    lon = e7_to_deg([it.y for it in items])
    return site.frame.to_enu_m(lon, lat).reshape(-1, 2)


def decode_flown(vm: VehicleMission, autopilot: str, site: MissionSite) -> Flown:
    uav, items = vm.uav_id, vm.mission
    nav = [it for it in items if it.command in NAV_COMMANDS and not (autopilot == "ardupilot" and it.seq == 0)]
    takeoffs = [it for it in nav if it.command == MavCmd.NAV_TAKEOFF]
    if not takeoffs or nav[0].command != MavCmd.NAV_TAKEOFF:
        raise MissionError(uav, "mission must start with NAV_TAKEOFF", nav[0].seq if nav else None)
    pos = _positions(site, nav)
    grid = site.terrain.grid
    inside = grid.contains(pos)
    if not np.all(inside):
        k = int(np.argmin(inside))
        raise MissionError(uav, f"item at [{pos[k, 0]:.1f}, {pos[k, 1]:.1f}] m lies outside the DEM", nav[k].seq)
    home = _positions(site, [items[0]])[0] if autopilot == "ardupilot" else pos[0]
    if not grid.contains(home[None, :])[0]:
        raise MissionError(uav, "home lies outside the DEM", 0)
    home_ground = float(site.terrain.elevation_at(home[None, :])[0])
    ground = site.terrain.elevation_at(pos)
    lonlat = site.frame.to_wgs84_deg(pos)
    offset = site.shift.apply(lonlat[:, 0], lonlat[:, 1], np.zeros(len(pos)))
    amsl = np.empty(len(nav))
    for k, it in enumerate(nav):
        if it.frame in AMSL_FRAMES:
            amsl[k] = it.z - offset[k]
        elif it.frame in REL_HOME_FRAMES:
            amsl[k] = it.z + home_ground
        elif it.frame in TERRAIN_FRAMES:
            amsl[k] = ground[k] + it.z
        else:
            raise MissionError(uav, f"NAV command {it.command} in non-global frame {it.frame}", it.seq)
    follows = [it.frame in TERRAIN_FRAMES for it in nav]
    if nav[-1].command == MavCmd.NAV_LAND and len(nav) > 1:  # flown at the previous height, then straight down
        amsl[-1] = ground[-1] + amsl[-2] - ground[-2] if follows[-1] else amsl[-2]
    return Flown([it.seq for it in nav], pos, amsl, amsl - ground, follows, home, home_ground)


def _associate(uav: str, flown: Flown, curve: ReferenceCurve, tol_m: float) -> list[int]:
    """Curve sample index of each flown point, in order along the curve (the earliest pass that fits)."""
    out, prev = [], 0
    for seq, p in zip(flown.seq, flown.positions_enu_m, strict=True):
        d = np.linalg.norm(curve.positions_enu_m[prev:] - p, axis=1)
        near = np.flatnonzero(d <= ON_CURVE_M)
        if len(near) == 0:
            near = np.flatnonzero(d <= tol_m)
        if len(near) == 0:
            raise MissionError(uav, f"waypoint lies {float(d.min()):.2f} m from the planned curve (tolerance "
                               f"{tol_m} m)", seq)  # fmt: skip
        start = int(near[0])
        run_end = start + int(np.argmax(np.append(d[start:] > tol_m, True)))
        idx = prev + start + int(np.argmin(d[start:run_end]))
        out.append(idx)
        prev = idx
    if out[0] != 0 or out[-1] != len(curve) - 1:
        gap = curve.total_length_m - float(curve.length_m[out[-1]]) + float(curve.length_m[out[0]])
        raise MissionError(uav, f"mission does not cover the whole planned path ({gap:.1f} m left out)")
    return out


def _check_legs(
    uav: str, flown: Flown, curve: ReferenceCurve, site: MissionSite, limits: LegLimits, circles: FloatArray
) -> tuple[tuple[float, float, float, float], FloatArray]:
    idx = _associate(uav, flown, curve, limits.lateral_tolerance_m)
    keep_out = np.vstack([limits.keep_out_circles_m, circles])
    p, clear_min, agl_max, lat_max, vert_max = flown.positions_enu_m, math.inf, 0.0, 0.0, 0.0
    samples = [p[:1]]
    for k in range(1, len(p)):
        seq, a, b, follows = flown.seq[k], p[k - 1], p[k], flown.follows_terrain[k]
        ends = (flown.alt_agl_m if follows else flown.alt_amsl_m)[k - 1 : k + 1]
        pos, alt, ground = leg_profile(a, b, float(ends[0]), float(ends[1]), site.terrain, follows)
        agl = alt - ground
        if float(agl.min()) < limits.min_clearance_m:
            j = int(np.argmin(agl))
            raise MissionError(uav, f"leg passes {agl[j]:.2f} m above the DEM at [{pos[j, 0]:.1f}, {pos[j, 1]:.1f}]"
                               f" m (minimum clearance {limits.min_clearance_m} m)", seq)  # fmt: skip
        if float(agl.max()) > limits.max_alt_agl_m:
            raise MissionError(uav, f"leg rises to {agl.max():.2f} m AGL (max {limits.max_alt_agl_m} m)", seq)
        if keep_out_clearance_m(a, b, keep_out) <= 0:
            raise MissionError(uav, "leg crosses a no-fly / exclusion circle", seq)
        section = slice(idx[k - 1], idx[k] + 1)
        d, t = point_segment_distance(curve.positions_enu_m[section], a, b)
        if float(d.max()) > limits.lateral_tolerance_m:
            raise MissionError(uav, f"leg strays {d.max():.2f} m from the planned curve (tolerance "
                               f"{limits.lateral_tolerance_m} m)", seq)  # fmt: skip
        if follows:
            at = site.terrain.elevation_at(a + t[:, None] * (b - a)) + ends[0] + t * (ends[1] - ends[0])
        else:
            at = ends[0] + t * (ends[1] - ends[0])
        vert_max = max(vert_max, float(np.max(np.abs(at - curve.planned_amsl_m[section]))))
        clear_min, agl_max, lat_max = (
            min(clear_min, float(agl.min())),
            max(agl_max, float(agl.max())),
            max(lat_max, float(d.max())),
        )
        samples.append(pos)
    return (clear_min, agl_max, lat_max, vert_max), np.vstack(samples)


def _decode_fence(vm: VehicleMission, site: MissionSite) -> tuple[FloatArray | None, FloatArray]:
    uav = vm.uav_id
    vertices = [it for it in vm.fence if it.command == MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION]
    circles = [it for it in vm.fence if it.command == MavCmd.NAV_FENCE_CIRCLE_EXCLUSION]
    other = [it for it in vm.fence if it not in vertices and it not in circles]
    if other:
        raise MissionError(uav, f"unexpected fence command {other[0].command}", other[0].seq)
    for it in vertices:
        if it.param1 != len(vertices) or len(vertices) < 3:
            raise MissionError(uav, f"fence vertex count (param1) is {it.param1}, polygon has {len(vertices)}"
                               " vertices (one inclusion polygon of >= 3 expected)", it.seq)  # fmt: skip
    for it in circles:
        if not it.param1 > 0:
            raise MissionError(uav, f"exclusion circle radius (param1) must be > 0 m, got {it.param1}", it.seq)
    polygon = _positions(site, vertices) if vertices else None
    centres = _positions(site, circles) if circles else np.zeros((0, 2))
    radii = np.array([it.param1 for it in circles]).reshape(-1, 1)
    return polygon, np.hstack([centres, radii])


def _check_fence(
    uav: str,
    flown: Flown,
    samples: FloatArray,
    polygon: FloatArray | None,
    circles: FloatArray,
    vm: VehicleMission,
    site: MissionSite,
) -> None:
    home = flown.home_enu_m
    rally = _positions(site, list(vm.rally)) if vm.rally else np.zeros((0, 2))
    if polygon is not None:
        if not points_in_polygon(home[None, :], polygon)[0]:
            raise MissionError(uav, "the inclusion fence leaves out home (PX4 rejects such a fence)")
        inside = points_in_polygon(samples, polygon)
        if not np.all(inside):
            k = int(np.argmin(inside))
            raise MissionError(uav, f"path leaves the inclusion fence at [{samples[k, 0]:.1f}, {samples[k, 1]:.1f}] m")
        if len(rally) and not np.all(points_in_polygon(rally, polygon)):
            raise MissionError(uav, "a rally point lies outside the inclusion fence")
    for cx, cy, r in circles:
        if math.hypot(home[0] - cx, home[1] - cy) <= r:
            raise MissionError(uav, f"home lies inside the exclusion circle at [{cx:.1f}, {cy:.1f}] m")
        if len(rally) and np.any(np.hypot(rally[:, 0] - cx, rally[:, 1] - cy) <= r):
            raise MissionError(uav, f"a rally point lies inside the exclusion circle at [{cx:.1f}, {cy:.1f}] m")


def _check_rtl(uav: str, flown: Flown, site: MissionSite, params: MissionParams, seq: int) -> float:
    last = flown.positions_enu_m[-1]
    alt = max(float(flown.alt_amsl_m[-1]), flown.home_ground_m + params.rtl_alt_rel_home_m)
    pos, z, ground = leg_profile(last, flown.home_enu_m, alt, alt, site.terrain, False)
    clearance = float(np.min(z - ground))
    if clearance < params.min_clearance_m:
        j = int(np.argmin(z - ground))
        raise MissionError(
            uav,
            f"the return to launch at {alt - flown.home_ground_m:.1f} m above home passes {clearance:.1f} m above "
            f"the terrain at [{pos[j, 0]:.1f}, {pos[j, 1]:.1f}] m (minimum {params.min_clearance_m} m): raise the "
            "vehicles' RTL altitude (and mission.rtl_alt_rel_home_m) or use end_action = 'land'",
            seq,
        )
    return clearance


def _check_launch_and_recovery(vm: VehicleMission, flown: Flown, params: MissionParams) -> None:
    """Home at the takeoff point; the mission ends by landing: NAV_LAND (at the path's end, which the curve
    association checks) or NAV_RETURN_TO_LAUNCH where the path ends at home."""
    uav, tol = vm.uav_id, params.lateral_tolerance_m
    off = float(np.linalg.norm(flown.home_enu_m - flown.positions_enu_m[0]))
    if off > tol:
        raise MissionError(uav, f"home lies {off:.1f} m from the takeoff point (the launch; tolerance {tol} m)", 0)
    last = vm.mission[-1]
    if last.command not in (MavCmd.NAV_LAND, MavCmd.NAV_RETURN_TO_LAUNCH):
        raise MissionError(uav, f"mission must end with NAV_LAND at its recovery point or NAV_RETURN_TO_LAUNCH, "
                           f"got command {last.command}", last.seq)  # fmt: skip
    if last.command == MavCmd.NAV_LAND and flown.seq[-1] != last.seq:
        raise MissionError(uav, "NAV_LAND must be the last positional item", flown.seq[-1])
    if last.command == MavCmd.NAV_RETURN_TO_LAUNCH:
        away = float(np.linalg.norm(flown.positions_enu_m[-1] - flown.home_enu_m))
        if away > tol:
            raise MissionError(
                uav,
                f"NAV_RETURN_TO_LAUNCH would fly {away:.1f} m back to home and land there, not at the recovery "
                f"point (the path's end; tolerance {tol} m): end with NAV_LAND there",
                last.seq,
            )


def _airspeed(vm: VehicleMission) -> float:
    """The one airspeed the mission sets (DO_CHANGE_SPEED, SPEED_TYPE_AIRSPEED), before its first leg."""
    uav = vm.uav_id
    speeds = [it for it in vm.mission if it.command == MavCmd.DO_CHANGE_SPEED]
    if len(speeds) != 1:
        raise MissionError(uav, f"the mission must set its airspeed once (one DO_CHANGE_SPEED), got {len(speeds)}")
    it = speeds[0]
    if it.param1 != SPEED_TYPE_AIRSPEED or not (math.isfinite(it.param2) and it.param2 > 0):
        raise MissionError(uav, f"DO_CHANGE_SPEED must set an airspeed (param1 0, param2 > 0 m/s), got param1 "
                           f"{it.param1:g}, param2 {it.param2:g}", it.seq)  # fmt: skip
    waypoints = [w.seq for w in vm.mission if w.command == MavCmd.NAV_WAYPOINT and w.seq > 0]
    if waypoints and it.seq > waypoints[0]:
        raise MissionError(uav, "DO_CHANGE_SPEED must come before the first waypoint", it.seq)
    return float(it.param2)


def _in_the_wind(sortie: SortieLimits) -> str:
    w = sortie.wind
    return f"in a {w.speed_m_s:g} m/s wind from {w.from_deg:g} deg" if w.speed_m_s > 0 else "in calm air"


def check_sortie(vm: VehicleMission, flown: Flown, params: MissionParams, sortie: SortieLimits) -> SortieStats:
    """Time the sortie along the items and check it against ``sortie`` (the module docstring has the model).

    The points are the flown ones (TAKEOFF at its height, the waypoints, LAND at the height it is reached
    at); with RTL the aircraft climbs to ``max(its height, home + rtl_alt_rel_home_m)`` and returns home at
    that height. A fixed-wing aircraft flies a climb or descent on the spot (a zero-length leg) at its
    maximum rate. Raises :class:`SortieError` naming the vehicle and the figures."""
    uav, lim = vm.uav_id, sortie.limits
    airspeed = _airspeed(vm)
    points = np.column_stack([flown.positions_enu_m, flown.alt_amsl_m])
    end_agl = float(flown.alt_agl_m[-1])
    if vm.mission[-1].command == MavCmd.NAV_RETURN_TO_LAUNCH:
        top = max(float(flown.alt_amsl_m[-1]), flown.home_ground_m + params.rtl_alt_rel_home_m)
        points = np.vstack([points, [*flown.positions_enu_m[-1], top], [*flown.home_enu_m, top]])
        end_agl = top - flown.home_ground_m
    timing = sortie_timing(points, float(flown.alt_agl_m[0]), end_agl, airspeed, sortie.wind, lim)
    if timing.stalled_at is not None:
        at = points[timing.stalled_at, :2].round(1).tolist()
        raise SortieError(uav, f"cannot make headway at {at} m {_in_the_wind(sortie)} at an airspeed of "
                          f"{airspeed:g} m/s")  # fmt: skip
    step = np.diff(points, axis=0)
    still = np.linalg.norm(step[:, :2], axis=1) <= _STILL_M
    on_the_spot_s = 0.0
    if not lim.can_slow_down:  # sortie_timing gives a zero-length leg no time for an aircraft that cannot hover
        dz = step[still, 2]
        on_the_spot_s = float(np.sum(np.maximum(dz, 0.0)) / lim.max_climb_m_s
                              + np.sum(np.maximum(-dz, 0.0)) / lim.max_descent_m_s)  # fmt: skip
    path_s = timing.path_s + on_the_spot_s
    total_s = timing.takeoff_s + path_s + timing.landing_s
    climb, descent = required_rates_m_s(points, timing.times_s)  # zero-time legs (on the spot) left out
    budget = sortie.air_time_budget_s
    if total_s > budget + 1e-6:
        raise SortieError(
            uav,
            f"sortie of {total_s:.0f} s (takeoff {timing.takeoff_s:.0f} s, path {path_s:.0f} s, landing "
            f"{timing.landing_s:.0f} s at an airspeed of {airspeed:g} m/s) exceeds the endurance of "
            f"{sortie.endurance_s:.0f} s less its {100 * sortie.reserve_fraction:g} % reserve ({budget:.0f} s) "
            f"{_in_the_wind(sortie)}",
        )
    if not lim.can_slow_down:
        if climb > lim.max_climb_m_s + 1e-6:
            raise SortieError(uav, f"needs a climb of {climb:.2f} m/s at {airspeed:g} m/s {_in_the_wind(sortie)}, "
                              f"above its maximum of {lim.max_climb_m_s:g} m/s")  # fmt: skip
        if descent > lim.max_descent_m_s + 1e-6:
            raise SortieError(uav, f"needs a descent of {descent:.2f} m/s at {airspeed:g} m/s "
                              f"{_in_the_wind(sortie)}, above its maximum of {lim.max_descent_m_s:g} m/s")  # fmt: skip
    return SortieStats(total_s, timing.takeoff_s, path_s, timing.landing_s, airspeed, climb, descent)
