"""QGC ``.plan`` export: re-imported by MAVSDK's own importer (no vehicle needed) to the same items."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gcs.errors import MissionError
from gcs.mission.convert import convert_path
from gcs.mission.items import MavCmd
from gcs.mission.qgc import import_with_mavsdk, item_differences, qgc_plan_document, qgc_plan_text, verify_plan
from planner.scenario import NoFlyZone
from tests.gcs import mission_helpers as mh


@pytest.fixture(scope="module")
def world():
    terrain = mh.terrain(7, relief_m=60.0)
    site = mh.site(
        terrain, (NoFlyZone("a", np.array([100.0, 100.0]), 30.0), NoFlyZone("b", np.array([1100.0, 150.0]), 25.0))
    )
    polyline = mh.curvy_path(np.random.default_rng(7), 1200.0, n=20).sample(1.0)
    lonlat = site.frame.to_wgs84_deg(np.array([[400.0, 400.0], [800.0, 900.0]]))
    rally = tuple((float(lat), float(lon)) for lon, lat in lonlat)
    return site, polyline, rally


@pytest.fixture(scope="module")
def home_loop():
    """A sortie recovered at its launch point: it ends with RTL under end_action "rtl"."""
    return mh.curvy_path(np.random.default_rng(7), 1200.0, n=20, closed=True).sample(1.0)


CASES = [("px4", "amsl", "rtl"), ("px4", "rel_home", "land"), ("ardupilot", "amsl", "rtl"),
         ("ardupilot", "rel_home", "land"), ("ardupilot", "terrain", "rtl")]  # fmt: skip


@pytest.mark.parametrize("autopilot, alt_frame, end", CASES)
def test_plan_reimports_through_mavsdk_to_the_same_items(world, home_loop, autopilot, alt_frame, end):
    site, polyline, rally = world
    params = mh.mission_params(alt_frame=alt_frame, end_action=end, camera_trigger_distance_m=15.0,
                           rally_points_lat_lon_deg=rally, rtl_alt_rel_home_m=150.0)  # fmt: skip
    cm = convert_path("uav1", home_loop if end == "rtl" else polyline, site, params, autopilot, 6.0)
    last = MavCmd.NAV_RETURN_TO_LAUNCH if end == "rtl" else MavCmd.NAV_LAND
    assert cm.vehicle_mission.mission[-1].command == last
    text = qgc_plan_text(cm)
    imported = import_with_mavsdk(text, autopilot)
    vm = cm.vehicle_mission
    assert len(imported.mission) == len(vm.mission) and len(vm.fence) == 4 + 2 and len(vm.rally) == 2
    assert item_differences(vm.mission, imported.mission) == []
    assert item_differences(vm.fence, imported.fence) == []
    assert item_differences(vm.rally, imported.rally) == []
    verify_plan(cm, text)


def test_plan_document_follows_the_qgc_format(world):
    site, polyline, _ = world
    for autopilot, firmware in (("px4", 12), ("ardupilot", 3)):
        cm = convert_path("uav1", polyline, site, mh.mission_params(rtl_alt_rel_home_m=150.0), autopilot, 6.0)
        doc = qgc_plan_document(cm)
        text = qgc_plan_text(cm)
        assert "NaN" not in text and json.loads(text) == doc
        assert (doc["fileType"], doc["version"], doc["mission"]["version"]) == ("Plan", 1, 2)
        assert doc["mission"]["firmwareType"] == firmware
        assert doc["mission"]["globalPlanAltitudeMode"] == 2  # Absolute, for GLOBAL_INT heights
        home = doc["mission"]["plannedHomePosition"]
        assert home[2] == pytest.approx(cm.home_alt_amsl_m, abs=0.01)
        items = doc["mission"]["items"]
        # ArduPilot's home (seq 0) travels as plannedHomePosition, not as an item.
        assert len(items) == len(cm.vehicle_mission.mission) - (autopilot == "ardupilot")
        assert all(len(it["params"]) == 7 and it["type"] == "SimpleItem" for it in items)
        nan_yaw = [it["params"][3] for it in items if it["command"] == MavCmd.NAV_WAYPOINT]
        assert set(nan_yaw) == ({None} if autopilot == "px4" else {0.0})
        assert [p["inclusion"] for p in doc["geoFence"]["polygons"]] == [True]
        assert sorted(c["circle"]["radius"] for c in doc["geoFence"]["circles"]) == [25.0, 30.0]


def test_a_plan_that_differs_fails_verification(world):
    site, polyline, _ = world
    cm = convert_path("uav1", polyline, site, mh.mission_params(rtl_alt_rel_home_m=150.0), "px4", 6.0)
    doc = qgc_plan_document(cm)
    doc["mission"]["items"][3]["params"][4] += 1e-5  # ~1 m north
    with pytest.raises(MissionError, match=r"uav 'uav1'.*differs in its mission.*seq 3"):
        verify_plan(cm, json.dumps(doc))
