"""Mission items per autopilot flavour, fence and rally, and the final-output checks catching bad items."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from gcs.errors import ConfigError, MissionError
from gcs.geo.geodetic import e7_to_deg
from gcs.mission.checks import check_vehicle_mission
from gcs.mission.convert import ConvertedMission, convert_path
from gcs.mission.items import MavCmd, MavFrame, MissionType, RawItem, VehicleMission
from gcs.mission.site import MissionSite
from planner import bezier
from planner.grid import GridSpec
from planner.plan import UavPath
from planner.scenario import NoFlyZone
from planner.terrain import Terrain
from tests.gcs import mission_helpers as mh

DO_AND_RTL = {MavCmd.DO_CHANGE_SPEED, MavCmd.DO_SET_CAM_TRIGG_DIST, MavCmd.NAV_RETURN_TO_LAUNCH}
NAV = {MavCmd.NAV_TAKEOFF, MavCmd.NAV_WAYPOINT, MavCmd.NAV_LAND}


@pytest.fixture(scope="module")
def world() -> tuple[MissionSite, np.ndarray]:
    terrain = mh.terrain(4, relief_m=70.0)
    site = mh.site(terrain, (NoFlyZone("mast", np.array([150.0, 1050.0]), 40.0),))
    path = mh.curvy_path(np.random.default_rng(4), 1200.0, n=25)
    return site, path.sample(1.0)


def convert(world, autopilot: str = "px4", **kw) -> ConvertedMission:
    site, polyline = world
    params = mh.mission_params(**{"rtl_alt_rel_home_m": 150.0, **kw})
    return convert_path("uav1", polyline, site, params, autopilot, 7.5)


def _common_rules(cm: ConvertedMission) -> None:
    items = cm.vehicle_mission.mission
    assert [it.seq for it in items] == list(range(len(items)))
    assert sum(it.current for it in items) == 1
    assert {it.mission_type for it in items} == {MissionType.MISSION}
    assert all(abs(it.x) <= 900_000_000 and abs(it.y) <= 1_800_000_000 for it in items)


@pytest.mark.parametrize(
    "alt_frame, nav_frame", [("amsl", MavFrame.GLOBAL_INT), ("rel_home", MavFrame.GLOBAL_RELATIVE_ALT_INT)]
)
def test_px4_items_use_global_frames_for_nav_and_mission_frame_for_do_and_rtl(world, alt_frame, nav_frame):
    cm = convert(world, "px4", alt_frame=alt_frame, camera_trigger_distance_m=20.0)
    items = cm.vehicle_mission.mission
    _common_rules(cm)
    assert items[0].command == MavCmd.NAV_TAKEOFF and items[0].current == 1
    assert not {it.frame for it in items} & {MavFrame.GLOBAL_TERRAIN_ALT, MavFrame.GLOBAL_TERRAIN_ALT_INT}
    assert {it.frame for it in items if it.command in DO_AND_RTL} == {MavFrame.MISSION}
    assert {it.frame for it in items if it.command in NAV} == {nav_frame}
    speed = [it for it in items if it.command == MavCmd.DO_CHANGE_SPEED]
    assert len(speed) == 1 and speed[0].param1 == 0.0 and speed[0].param2 == 7.5  # the cruise airspeed
    cam = [it.param1 for it in items if it.command == MavCmd.DO_SET_CAM_TRIGG_DIST]
    assert cam == [20.0, 0.0]  # start after take-off, stop before the end
    assert items[-1].command == MavCmd.NAV_LAND  # the path ends away from home: land there, even with "rtl"
    assert all(math.isnan(it.param4) for it in items if it.command in NAV)  # keep heading mode


def test_px4_refuses_terrain_frame_naming_the_vehicle(world):
    with pytest.raises(MissionError, match=r"uav 'uav1'.*terrain"):
        convert(world, "px4", alt_frame="terrain")


@pytest.mark.parametrize("alt_frame", ["amsl", "rel_home", "terrain"])
def test_ardupilot_has_home_at_seq_0_and_no_nan(world, alt_frame):
    site, polyline = world
    cm = convert(world, "ardupilot", alt_frame=alt_frame, end_action="land")
    items = cm.vehicle_mission.mission
    _common_rules(cm)
    home = items[0]
    assert (home.command, home.frame, home.current) == (MavCmd.NAV_WAYPOINT, MavFrame.GLOBAL_INT, 0)
    assert home.z == pytest.approx(float(site.terrain.elevation_at(polyline[:1, :2])[0]), abs=0.01)
    assert items[1].command == MavCmd.NAV_TAKEOFF and items[1].current == 1
    for it in (*items, *cm.vehicle_mission.fence):
        assert all(math.isfinite(p) for p in (it.param1, it.param2, it.param3, it.param4)), it
    terrain_frames = {it.seq for it in items if it.frame == MavFrame.GLOBAL_TERRAIN_ALT_INT}
    assert bool(terrain_frames) == (alt_frame == "terrain")
    assert items[-1].command == MavCmd.NAV_LAND


def test_relative_heights_come_from_the_same_dem_with_home_on_the_ground(world):
    site, _ = world
    cm = convert(world, "px4", alt_frame="rel_home")
    amsl = convert(world, "px4", alt_frame="amsl")
    home_ground = float(site.terrain.elevation_at(cm.home_enu_m[None, :])[0])
    rel = [it.z for it in cm.vehicle_mission.mission if it.command == MavCmd.NAV_WAYPOINT]
    absolute = [it.z for it in amsl.vehicle_mission.mission if it.command == MavCmd.NAV_WAYPOINT]
    assert len(rel) == len(absolute)
    assert np.allclose(np.array(rel) + home_ground, absolute, atol=0.011)
    takeoff = cm.vehicle_mission.mission[0]
    assert takeoff.z == pytest.approx(float(cm.curve.alt_agl_m[0]), abs=0.01)  # = AGL over home


def test_takeoff_height_can_differ_from_the_path_start(world):
    cm = convert(world, "px4", takeoff_alt_agl_m=60.0)
    items = cm.vehicle_mission.mission
    first_wp = next(it for it in items if it.command == MavCmd.NAV_WAYPOINT)
    assert (first_wp.x, first_wp.y) == (items[0].x, items[0].y)  # climb over home, then the path's start height
    assert items[0].z - first_wp.z == pytest.approx(60.0 - float(cm.curve.alt_agl_m[0]), abs=0.02)


@pytest.mark.parametrize("autopilot", ["inav", "PX4", ""])
def test_unknown_autopilot_flavour_is_an_error_naming_the_vehicle(world, autopilot):
    with pytest.raises(MissionError, match=rf"uav 'uav1'.*unknown autopilot flavour '{autopilot}'"):
        convert(world, autopilot)


def test_fence_is_area_plus_margin_with_vertex_count_and_no_fly_circles(world):
    site, _ = world
    cm = convert(world, "px4", fence_margin_m=25.0)
    fence = cm.vehicle_mission.fence
    vertices = [it for it in fence if it.command == MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION]
    circles = [it for it in fence if it.command == MavCmd.NAV_FENCE_CIRCLE_EXCLUSION]
    assert [it.seq for it in fence] == list(range(len(fence)))
    assert {it.mission_type for it in fence} == {MissionType.FENCE}
    assert len(vertices) == 4 and all(it.param1 == 4.0 for it in vertices)
    corners = site.frame.to_enu_m(e7_to_deg([v.y for v in vertices]), e7_to_deg([v.x for v in vertices]))
    assert np.allclose(corners.min(axis=0), [-25.0, -25.0], atol=0.02)
    assert np.allclose(corners.max(axis=0), [1225.0, 1225.0], atol=0.02)
    assert [c.param1 for c in circles] == [40.0]
    centre = site.frame.to_enu_m(e7_to_deg(circles[0].y), e7_to_deg(circles[0].x))[0]
    assert np.allclose(centre, [150.0, 1050.0], atol=0.02)
    assert convert(world, "px4", fence=False).vehicle_mission.fence == ()


def test_rally_points_are_relative_to_home_from_the_dem(world):
    site, _ = world
    lonlat = site.frame.to_wgs84_deg(np.array([[300.0, 300.0], [900.0, 800.0]]))
    rally_deg = tuple((float(lat), float(lon)) for lon, lat in lonlat)
    cm = convert(world, "px4", rally_points_lat_lon_deg=rally_deg, rally_alt_agl_m=40.0)
    rally = cm.vehicle_mission.rally
    home_ground = float(site.terrain.elevation_at(cm.home_enu_m[None, :])[0])
    expected = site.terrain.elevation_at(np.array([[300.0, 300.0], [900.0, 800.0]])) + 40.0 - home_ground
    assert [(it.command, it.frame, it.mission_type) for it in rally] == [(MavCmd.NAV_RALLY_POINT, 3, 2)] * 2
    assert np.allclose([it.z for it in rally], expected, atol=0.06)  # positions rounded to degE7


def test_mission_params_reject_bad_values():
    with pytest.raises(ConfigError, match="mission.alt_frame"):
        mh.mission_params(alt_frame="agl")
    with pytest.raises(ConfigError, match="mission.min_clearance_m"):
        mh.mission_params(min_clearance_m=130.0, max_alt_agl_m=120.0)
    with pytest.raises(ConfigError, match="mission.takeoff_alt_agl_m"):
        mh.mission_params(takeoff_alt_agl_m=3.0)


# --- the final-output checks catch bad items (they run on the items, not on the converter's intent) ---


def _tamper(cm: ConvertedMission, index: int, **changes) -> VehicleMission:
    items = list(cm.vehicle_mission.mission)
    items[index] = dataclasses.replace(items[index], **changes)
    return dataclasses.replace(cm.vehicle_mission, mission=tuple(items))


def _recheck(world, cm: ConvertedMission, vm: VehicleMission) -> None:
    site, _ = world
    check_vehicle_mission(vm, cm.autopilot, cm.params, site, cm.curve)


def _mid_waypoint(cm: ConvertedMission) -> RawItem:
    wps = [it for it in cm.vehicle_mission.mission if it.command == MavCmd.NAV_WAYPOINT and it.seq > 0]
    return wps[len(wps) // 2]


def test_checks_pass_on_the_produced_items(world):
    cm = convert(world, "ardupilot")
    _recheck(world, cm, cm.vehicle_mission)


@pytest.mark.parametrize(
    "autopilot, change, match",
    [
        ("ardupilot", {"param1": float("nan")}, "param1 is nan"),
        ("px4", {"param2": float("inf")}, "param2 is inf"),
        ("px4", {"x": 950_000_000}, "out of range"),
        ("px4", {"y": -1_900_000_000}, "out of range"),
        ("px4", {"z": float("nan")}, "altitude z is nan"),
        ("px4", {"current": 1}, "exactly one current"),
        ("px4", {"frame": MavFrame.GLOBAL_TERRAIN_ALT_INT}, "PX4 rejects terrain frame"),
        ("ardupilot", {"frame": MavFrame.GLOBAL_TERRAIN_ALT_INT}, "terrain frame 11 used"),
        ("px4", {"seq": 99}, "seq 0"),
        ("px4", {"mission_type": MissionType.FENCE}, "mission_type"),
    ],
)
def test_bad_item_values_are_errors_naming_vehicle_and_item(world, autopilot, change, match):
    cm = convert(world, autopilot)
    seq = _mid_waypoint(cm).seq
    with pytest.raises(MissionError, match=rf"uav 'uav1' item {seq}.*{match}|uav 'uav1'.*{match}"):
        _recheck(world, cm, _tamper(cm, seq, **change))


def test_px4_do_command_in_a_global_frame_is_caught(world):
    cm = convert(world, "px4")
    speed = next(it for it in cm.vehicle_mission.mission if it.command == MavCmd.DO_CHANGE_SPEED)
    with pytest.raises(MissionError, match=rf"item {speed.seq}: PX4 needs MAV_FRAME_MISSION"):
        _recheck(world, cm, _tamper(cm, speed.seq, frame=MavFrame.GLOBAL_INT))


def test_ardupilot_without_home_is_caught(world):
    cm = convert(world, "ardupilot")
    items = cm.vehicle_mission.mission[1:]
    renumbered = tuple(dataclasses.replace(it, seq=k) for k, it in enumerate(items))
    with pytest.raises(MissionError, match="seq 0 must be home"):
        _recheck(world, cm, dataclasses.replace(cm.vehicle_mission, mission=renumbered))


def test_waypoint_moved_sideways_or_lowered_is_caught(world):
    site, _ = world
    cm = convert(world, "px4")
    wp = _mid_waypoint(cm)
    with pytest.raises(MissionError, match=rf"item {wp.seq}.*planned curve"):
        _recheck(world, cm, _tamper(cm, wp.seq, x=wp.x + 500))  # ~5.6 m north
    ground = float(site.terrain.elevation_at(site.frame.to_enu_m(e7_to_deg(wp.y), e7_to_deg(wp.x)))[0])
    with pytest.raises(MissionError, match=r"above the DEM.*minimum clearance"):
        _recheck(world, cm, _tamper(cm, wp.seq, z=ground + 3.0))
    with pytest.raises(MissionError, match=r"AGL \(max 120.0 m\)"):
        _recheck(world, cm, _tamper(cm, wp.seq, z=ground + 300.0))


def _renumbered(cm: ConvertedMission, items) -> VehicleMission:
    return dataclasses.replace(cm.vehicle_mission, mission=tuple(dataclasses.replace(it, seq=k)
                                                                 for k, it in enumerate(items)))  # fmt: skip


def test_dropped_last_waypoint_is_caught(world):
    cm = convert(world, "px4")  # ..., last waypoint, LAND: drop both
    items = cm.vehicle_mission.mission[:-2]
    with pytest.raises(MissionError, match="does not cover the whole planned path"):
        _recheck(world, cm, _renumbered(cm, items))


def test_a_mission_that_does_not_land_at_its_recovery_point_is_caught(world):
    cm = convert(world, "px4")
    items = cm.vehicle_mission.mission
    assert items[-1].command == MavCmd.NAV_LAND
    with pytest.raises(MissionError, match=rf"item {len(items) - 2}: mission must end with NAV_LAND"):
        _recheck(world, cm, _renumbered(cm, items[:-1]))  # ends in the air over the last waypoint
    rtl = dataclasses.replace(items[-1], command=MavCmd.NAV_RETURN_TO_LAUNCH, frame=MavFrame.MISSION, param4=0.0)
    with pytest.raises(MissionError, match=r"NAV_RETURN_TO_LAUNCH would fly .* m back to home .* not at the recovery"):
        _recheck(world, cm, _renumbered(cm, (*items[:-1], rtl)))


def test_ardupilot_home_away_from_the_launch_point_is_caught(world):
    cm = convert(world, "ardupilot")
    home = cm.vehicle_mission.mission[0]
    with pytest.raises(MissionError, match=r"item 0: home lies 5\.\d m from the takeoff point"):
        _recheck(world, cm, _tamper(cm, 0, x=home.x + 500))  # ~5.6 m north


def test_fence_errors_are_caught(world):
    cm = convert(world, "px4")
    fence = list(cm.vehicle_mission.fence)
    fence[1] = dataclasses.replace(fence[1], param1=3.0)
    with pytest.raises(MissionError, match="vertex count"):
        _recheck(world, cm, dataclasses.replace(cm.vehicle_mission, fence=tuple(fence)))
    # An exclusion circle around home: refused (PX4 rejects it too), and so is one across the path.
    home = cm.vehicle_mission.mission[0]
    circle = dataclasses.replace(cm.vehicle_mission.fence[-1], x=home.x, y=home.y, param1=5.0)
    with pytest.raises(MissionError, match="home lies inside the exclusion circle|crosses a no-fly"):
        _recheck(world, cm, dataclasses.replace(cm.vehicle_mission, fence=(*cm.vehicle_mission.fence[:-1], circle)))
    wp = _mid_waypoint(cm)
    circle = dataclasses.replace(cm.vehicle_mission.fence[-1], x=wp.x, y=wp.y, param1=5.0)
    with pytest.raises(MissionError, match="crosses a no-fly / exclusion circle"):
        _recheck(world, cm, dataclasses.replace(cm.vehicle_mission, fence=(*cm.vehicle_mission.fence[:-1], circle)))


def test_leg_clipping_a_ridge_between_waypoints_is_caught():
    # Two waypoints 20 m either side of a one-cell ridge: both are high enough above their own ground,
    # but the straight leg between them passes the crest too low. Only sampling between waypoints sees it.
    grid = GridSpec.from_extent(300.0, 200.0, 10.0)
    z = np.full(grid.shape, 100.0)
    z[:, 15] += 40.0  # crest on the cell-centre line x = 155 m
    terrain = Terrain(grid, z, "synthetic")
    site = mh.site(terrain)
    polyline = np.column_stack([np.linspace(20, 280, 131), np.full(131, 95.0), 70.0 + 0 * np.linspace(20, 280, 131)])
    cm = convert_path("uav1", polyline, site, mh.mission_params(rtl_alt_rel_home_m=60.0), "px4", 8.0)
    assert cm.report.min_clearance_m >= 10.0
    # Keep only the take-off and the last waypoint, both lowered 25 m: 45 m above the flat ground at either
    # end (fine there), but the straight leg between them passes only 5 m over the 40 m crest.
    items = cm.vehicle_mission.mission
    ends = [items[0], *[it for it in items if it.command == MavCmd.NAV_WAYPOINT][-1:]]
    lowered = [dataclasses.replace(it, z=it.z - 25.0) for it in ends]
    tail = [it for it in items if it.command == MavCmd.NAV_RETURN_TO_LAUNCH]
    rebuilt = (lowered[0], *[it for it in items if it.command == MavCmd.DO_CHANGE_SPEED], lowered[1], *tail)
    rebuilt = tuple(dataclasses.replace(it, seq=k) for k, it in enumerate(rebuilt))
    vm = dataclasses.replace(cm.vehicle_mission, mission=rebuilt)
    with pytest.raises(MissionError, match=r"passes 5.00 m above the DEM at \[155.0, 95.0\]"):
        check_vehicle_mission(vm, "px4", cm.params, site, cm.curve)


def test_rtl_only_where_the_sortie_ends_at_home_so_no_unplanned_return_over_higher_ground():
    # Home and the path's end are on low ground with a 150 m hill between them that the path goes around.
    # With end_action "rtl", the old mission flew RTL straight back over the hill; now it lands at the end.
    grid = GridSpec.from_extent(1000.0, 1000.0, 10.0)
    xc, yc = grid.x_centres_m()[None, :], grid.y_centres_m()[:, None]
    z = 100.0 + 150.0 * np.exp(-(((xc - 500.0) / 80.0) ** 2 + ((yc - 200.0) / 80.0) ** 2))
    site = mh.site(Terrain(grid, z, "synthetic"))
    xy = np.array([[150.0, 200.0], [150.0, 700.0], [850.0, 700.0], [850.0, 200.0]])
    path = UavPath("uav1", bezier.polyline_to_chain(np.column_stack([xy, np.full(4, 40.0)])), 8.0)
    away = convert_path("uav1", path.sample(1.0), site, mh.mission_params(rtl_alt_rel_home_m=40.0), "px4", 8.0)
    last = away.vehicle_mission.mission[-1]
    assert last.command == MavCmd.NAV_LAND and away.report.rtl_min_clearance_m is None
    end = site.frame.to_enu_m(e7_to_deg(last.y), e7_to_deg(last.x))[0]
    assert np.linalg.norm(end - [850.0, 200.0]) < 0.02  # at the recovery point, not home
    # Back home around the hill: the recovery point is home, so RTL ends the mission (climbing to 40 m there).
    loop = np.vstack([xy, [[150.0, 200.0]]])
    home_path = UavPath("uav1", bezier.polyline_to_chain(np.column_stack([loop, np.full(5, 40.0)])), 8.0)
    rtl = convert_path("uav1", home_path.sample(1.0), site, mh.mission_params(rtl_alt_rel_home_m=40.0), "px4", 8.0)
    assert rtl.vehicle_mission.mission[-1].command == MavCmd.NAV_RETURN_TO_LAUNCH
    assert rtl.report.rtl_min_clearance_m == pytest.approx(40.0, abs=0.05)
    land = convert_path("uav1", home_path.sample(1.0), site, mh.mission_params(end_action="land"), "px4", 8.0)
    assert land.vehicle_mission.mission[-1].command == MavCmd.NAV_LAND and land.report.rtl_min_clearance_m is None
