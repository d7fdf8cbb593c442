"""Missions are sorties: TAKEOFF at the launch point, LAND at the recovery point (or RTL when that is home), in
both dialects and through a real upload, download and flight on the mocks; and the sortie's air time, timed
along the produced items in the wind, must fit the endurance less its reserve."""

from __future__ import annotations

import asyncio
import dataclasses
import math
from dataclasses import replace

import numpy as np
import pytest

from gcs.config.fleet import VehicleConfig
from gcs.errors import MissionError, SortieError
from gcs.geo.geodetic import e7_to_deg
from gcs.mission.checks import check_vehicle_mission
from gcs.mission.convert import ConvertedMission, convert_path
from gcs.mission.items import MavCmd, MavFrame
from gcs.mission.site import MissionSite
from gcs.mission.sortie import SortieLimits
from gcs.uplink.compare import compare_plan
from gcs.uplink.fleet import Fleet
from gcs.uplink.results import format_results
from planner.flight import VehicleLimits, Wind
from planner.grid import GridSpec
from planner.terrain import Terrain
from sitl_mocks.runner import MockRunner
from sitl_mocks.spec import UdpLinkSpec, VehicleSpec
from tests.gcs import mission_helpers as mh
from tests.gcs.uplink_support import FAST, free_udp_port, run

GROUND_M = 100.0
AGL_M = 40.0
LAUNCH = (200.0, 100.0)
FIXED_WING = VehicleLimits(min_turn_radius_m=60.0, max_climb_m_s=3.0, max_descent_m_s=2.0)


def _flat() -> MissionSite:
    grid = GridSpec.from_extent(600.0, 1000.0, 10.0)
    return mh.site(Terrain(grid, np.full(grid.shape, GROUND_M), "synthetic"))


def _line(xy: list[tuple[float, float]], agl_m: float = AGL_M, step_m: float = 5.0) -> np.ndarray:
    """``[x, y, agl]`` every ``step_m`` along the polyline through ``xy``."""
    out = [np.array(xy[0], dtype=float)]
    for a, b in zip(xy[:-1], xy[1:], strict=True):
        a, b = np.asarray(a, float), np.asarray(b, float)
        n = max(1, int(math.ceil(np.linalg.norm(b - a) / step_m)))
        out += [a + (b - a) * k / n for k in range(1, n + 1)]
    pts = np.asarray(out)
    return np.column_stack([pts, np.full(len(pts), agl_m)])


NORTH = _line([LAUNCH, (200.0, 900.0)])  # 800 m due north, recovered at its end
LOOP = _line([LAUNCH, (200.0, 500.0), (300.0, 500.0), (300.0, 100.0), LAUNCH])  # 1000 m, recovered at launch


def _convert(polyline, autopilot="px4", sortie=None, speed=8.0, site=None, uav_id="uav1", **params) -> ConvertedMission:
    p = mh.mission_params(**{"rtl_alt_rel_home_m": 30.0, **params})
    return convert_path(uav_id, polyline, site or _flat(), p, autopilot, speed, sortie)


def _enu(site: MissionSite, item) -> np.ndarray:
    return site.frame.to_enu_m(e7_to_deg(item.y), e7_to_deg(item.x))[0]


# --- takeoff at launch, landing at recovery, per dialect ----------------------------------------------------------


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
@pytest.mark.parametrize(
    "path, end_action, last",
    [
        ("north", "land", MavCmd.NAV_LAND),
        ("north", "rtl", MavCmd.NAV_LAND),  # recovered away from home: land there, never an unplanned RTL leg
        ("loop", "rtl", MavCmd.NAV_RETURN_TO_LAUNCH),  # recovered at home: RTL lands there
        ("loop", "land", MavCmd.NAV_LAND),
    ],
)
@pytest.mark.parametrize("alt_frame", ["amsl", "rel_home"])
def test_missions_take_off_at_launch_and_land_at_recovery(autopilot, path, end_action, last, alt_frame):
    site = _flat()
    polyline = NORTH if path == "north" else LOOP
    cm = _convert(polyline, autopilot, end_action=end_action, alt_frame=alt_frame, camera_trigger_distance_m=20.0)
    items = cm.vehicle_mission.mission
    nav_frame = MavFrame.GLOBAL_INT if alt_frame == "amsl" else MavFrame.GLOBAL_RELATIVE_ALT_INT
    first_height = (GROUND_M if alt_frame == "amsl" else 0.0) + AGL_M
    if autopilot == "ardupilot":  # home at seq 0, on the ground at the launch point; the takeoff is current
        assert (items[0].command, items[0].frame, items[0].current) == (MavCmd.NAV_WAYPOINT, MavFrame.GLOBAL_INT, 0)
        assert np.allclose(_enu(site, items[0]), LAUNCH, atol=0.02) and items[0].z == pytest.approx(GROUND_M)
        items = items[1:]
    takeoff = items[0]
    assert (takeoff.command, takeoff.frame, takeoff.current) == (MavCmd.NAV_TAKEOFF, nav_frame, 1)
    assert np.allclose(_enu(site, takeoff), LAUNCH, atol=0.02) and takeoff.z == pytest.approx(first_height)
    assert (items[-2].command, items[-2].param1) == (MavCmd.DO_SET_CAM_TRIGG_DIST, 0.0)  # camera off first
    assert items[-1].command == last
    if last == MavCmd.NAV_LAND:
        assert items[-1].frame == nav_frame
        assert np.allclose(_enu(site, items[-1]), polyline[-1, :2], atol=0.02)  # the recovery point
    else:
        assert (items[-1].frame, items[-1].x, items[-1].y) == (MavFrame.MISSION, 0, 0)
    assert [it.command for it in items].count(MavCmd.NAV_TAKEOFF) == 1


def test_the_mocks_hold_and_fly_the_sorties_from_launch_to_recovery():
    """Real MAVSDK over UDP: upload with verification, download, compare, then fly them on the mocks."""
    site = _flat()
    lon, lat = site.frame.to_wgs84_deg(np.array([LAUNCH]))[0]
    missions = {
        "uav1": _convert(NORTH, "px4"),  # lands at the north end
        "uav2": _convert(LOOP, "ardupilot", uav_id="uav2"),  # RTL: lands at home, its launch point
    }
    port = free_udp_port()
    specs = [
        (VehicleSpec(sysid, missions[u].autopilot, name=u, heartbeat_interval_s=0.25, time_scale=500.0,
                     home_lat_deg=float(lat), home_lon_deg=float(lon), home_alt_amsl_m=GROUND_M),
         UdpLinkSpec(gcs_port=port))
        for sysid, u in ((1, "uav1"), (2, "uav2"))
    ]  # fmt: skip
    url = f"udpin://127.0.0.1:{port}"
    vehicles = [
        VehicleConfig(u, url, sysid, missions[u].autopilot, 8.0, 1200.0) for sysid, u in ((1, "uav1"), (2, "uav2"))
    ]
    plans = {u: m.vehicle_mission for u, m in missions.items()}
    with MockRunner(specs) as runner:

        async def go() -> tuple:
            async with Fleet(vehicles, FAST) as fleet:
                uploaded = await fleet.upload(plans)
                downloaded = {u: await fleet.download(u) for u in plans}
                started = await fleet.start()
                for _ in range(200):
                    if all(runner.inspect(s, lambda v: v.flight.finished) for s in (1, 2)):
                        break
                    await asyncio.sleep(0.05)
                return uploaded, downloaded, started

        uploaded, downloaded, started = run(go())
        assert all(r.ok for r in (*uploaded.values(), *started.values())), format_results(uploaded)
        ends = {s: runner.inspect(s, lambda v: (v.flight.finished, v.flight.lat_deg, v.flight.lon_deg)) for s in (1, 2)}
    for uav_id, m in missions.items():
        sent, got = m.vehicle_mission.mission, downloaded[uav_id].mission
        assert compare_plan(sent, got, m.autopilot, 0) is None
        assert uploaded[uav_id].verified["mission"] == len(sent)
        first = 1 if m.autopilot == "ardupilot" else 0  # ArduPilot reports its own home as item 0
        assert got[first].command == MavCmd.NAV_TAKEOFF and got[-1].command == sent[-1].command
    assert downloaded["uav1"].mission[-1].command == MavCmd.NAV_LAND
    assert downloaded["uav2"].mission[-1].command == MavCmd.NAV_RETURN_TO_LAUNCH
    for sysid, recovery in ((1, NORTH[-1, :2]), (2, np.array(LAUNCH))):
        finished, lat_deg, lon_deg = ends[sysid]
        assert finished
        assert np.linalg.norm(site.frame.to_enu_m(lon_deg, lat_deg)[0] - recovery) < 0.5


# --- the sortie's air time along the items ------------------------------------------------------------------------


def test_air_time_along_the_items_in_calm_air_and_in_the_wind():
    # 800 m north at 40 m AGL over flat ground at 8 m/s: climb 40 / 3, level 800 / g, descend 40 / 2.
    vertical = AGL_M / 3.0 + AGL_M / 2.0
    calm = _convert(NORTH).report
    assert calm.sortie_time_s == pytest.approx(vertical + 800.0 / 8.0, abs=0.05)
    assert (calm.endurance_s, calm.reserve_s, calm.wind_m_s) == (None, None, 0.0)
    head = _convert(NORTH, sortie=SortieLimits(wind=Wind(4.0, 0.0))).report  # from the north: head wind
    assert head.sortie_time_s == pytest.approx(vertical + 800.0 / 4.0, abs=0.05)
    cross = _convert(NORTH, sortie=SortieLimits(wind=Wind(4.0, 90.0))).report
    assert cross.sortie_time_s == pytest.approx(vertical + 800.0 / math.sqrt(64.0 - 16.0), abs=0.05)
    assert (cross.wind_m_s, cross.wind_from_deg) == (4.0, 90.0)


def test_a_sortie_longer_than_the_endurance_less_its_reserve_is_refused_with_the_figures():
    ok = _convert(NORTH, sortie=SortieLimits(endurance_s=200.0, reserve_fraction=0.2)).report  # 160 s allowed
    assert ok.sortie_time_s == pytest.approx(133.3, abs=0.1)
    assert (ok.endurance_s, ok.reserve_s) == (200.0, pytest.approx(40.0))
    with pytest.raises(SortieError, match=r"uav 'uav1': sortie of 133 s \(takeoff 13 s, path 100 s, landing 20 s at "
                       r"an airspeed of 8 m/s\) exceeds the endurance of 150 s less its 20 % reserve \(120 s\) in calm"
                       r" air"):  # fmt: skip
        _convert(NORTH, sortie=SortieLimits(endurance_s=150.0))
    # The same 160 s that fit in calm air do not fit against a 4 m/s head wind (233 s).
    with pytest.raises(SortieError, match=r"sortie of 233 s .* \(160 s\) in a 4 m/s wind from 0 deg"):
        _convert(NORTH, sortie=SortieLimits(endurance_s=200.0, wind=Wind(4.0, 0.0)))
    with pytest.raises(SortieError, match=r"cannot make headway at \[200.0, 100.0\] m in a 9 m/s wind from 0 deg"):
        _convert(NORTH, sortie=SortieLimits(wind=Wind(9.0, 0.0)))


def _flown_length_m(site: MissionSite, cm: ConvertedMission) -> float:
    nav = [it for it in cm.vehicle_mission.mission if it.command in (MavCmd.NAV_TAKEOFF, MavCmd.NAV_WAYPOINT)]
    xy = np.array([_enu(site, it) for it in nav if not (cm.autopilot == "ardupilot" and it.seq == 0)])
    return float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())


def test_the_rtl_climb_and_descent_at_home_are_part_of_the_sortie():
    site = _flat()
    cm = _convert(LOOP, end_action="land", site=site)
    land = cm.report.sortie_time_s
    low = _convert(LOOP, rtl_alt_rel_home_m=30.0).report.sortie_time_s  # RTL altitude below the path: no climb
    high = _convert(LOOP, rtl_alt_rel_home_m=100.0).report.sortie_time_s  # climbs 60 m, then 100 m down
    assert low == pytest.approx(land, abs=0.05)
    assert high - land == pytest.approx(60.0 / 3.0 + 60.0 / 2.0, abs=0.05)
    length = _flown_length_m(site, cm)  # the legs cut the loop's corners within the lateral tolerance
    assert 990.0 < length < 1000.0
    assert land == pytest.approx(AGL_M / 3.0 + length / 8.0 + AGL_M / 2.0, abs=0.01)


def _ramp(slope: float = 0.5) -> MissionSite:
    grid = GridSpec.from_extent(400.0, 800.0, 10.0)
    return mh.site(Terrain(grid, GROUND_M + slope * grid.y_centres_m()[:, None] + 0 * grid.x_centres_m(), "synthetic"))


def test_a_multirotor_slows_down_on_steep_climbs_and_a_fixed_wing_aircraft_is_refused_them():
    # 400 m up a 1:2 slope at 40 m AGL: 200 m of climb. At 8 m/s that needs 4 m/s of climb.
    up = _line([(200.0, 100.0), (200.0, 500.0)])
    multirotor = _convert(up, site=_ramp()).report.sortie_time_s
    assert multirotor == pytest.approx(AGL_M / 3.0 + 200.0 / 3.0 + AGL_M / 2.0, abs=0.1)  # climb-limited
    with pytest.raises(SortieError, match=r"needs a climb of 4.00 m/s at 8 m/s in calm air, above its maximum of 3"):
        _convert(up, site=_ramp(), sortie=SortieLimits(limits=FIXED_WING))
    strong = _convert(up, site=_ramp(), sortie=SortieLimits(limits=replace(FIXED_WING, max_climb_m_s=5.0))).report
    assert strong.sortie_time_s == pytest.approx(AGL_M / 5.0 + 400.0 / 8.0 + AGL_M / 2.0, abs=0.1)
    down = _line([(200.0, 500.0), (200.0, 100.0)])
    with pytest.raises(SortieError, match=r"needs a descent of 4.00 m/s .* above its maximum of 2"):
        _convert(down, site=_ramp(), sortie=SortieLimits(limits=replace(FIXED_WING, max_climb_m_s=5.0)))


def test_the_air_time_is_measured_on_the_items_not_on_the_configured_speed():
    site = _flat()
    cm = _convert(NORTH, site=site)
    items = list(cm.vehicle_mission.mission)
    k = next(i for i, it in enumerate(items) if it.command == MavCmd.DO_CHANGE_SPEED)
    items[k] = dataclasses.replace(items[k], param2=16.0)
    vm = dataclasses.replace(cm.vehicle_mission, mission=tuple(items))
    stats = check_vehicle_mission(vm, "px4", cm.params, site, cm.curve, SortieLimits(endurance_s=120.0))
    assert stats.sortie.path_s == pytest.approx(800.0 / 16.0, abs=0.05)  # twice the speed: fits 96 s now
    with pytest.raises(SortieError, match="sortie of 83 s"):
        check_vehicle_mission(vm, "px4", cm.params, site, cm.curve, SortieLimits(endurance_s=90.0))
    items[k] = dataclasses.replace(items[k], param1=1.0)  # a ground speed: the wind model does not apply
    with pytest.raises(MissionError, match=rf"item {k}: DO_CHANGE_SPEED must set an airspeed"):
        check_vehicle_mission(dataclasses.replace(vm, mission=tuple(items)), "px4", cm.params, site, cm.curve)
