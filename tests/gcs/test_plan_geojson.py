"""``plan.geojson``'s sorties: launch, recovery, air time in the wind, endurance, reserve, launch delay and limits,
written consistently with the plan and read back (also from files written before they existed)."""

from __future__ import annotations

import copy
import json
from typing import Any

import numpy as np
import pytest

from gcs.config.load import DEFAULT_SCENARIO, load_config
from gcs.outputs.plan_geojson import PlanFormatError, plan_document, plan_geojson, read_plan
from gcs.planning.run import plan_scenario
from gcs.planning.types import PlanRequest
from gcs.planning.world import planning_inputs
from planner import bezier
from planner.flight import VehicleLimits, Wind
from planner.plan import UavPath
from planner.safety import FlightRules, check_path
from planner.scenario import Scenario, UavSpec, UavTeam
from tests.gcs.mission_helpers import ORIGIN, terrain

LIMITS = VehicleLimits(max_climb_m_s=2.5, max_descent_m_s=1.5, min_separation_m=40.0)
ALT_M = 40.0


def _straight_north(wind: Wind, relief_m: float = 80.0) -> tuple[Scenario, UavPath, UavSpec]:
    """One multirotor flying 400 m due north at 40 m AGL over hilly terrain, launched 30 s after the start."""
    t = terrain(seed=3, size_m=600.0, relief_m=relief_m)
    spec = UavSpec("uav1", np.array([100.0, 100.0]), np.array([100.0, 500.0]), 8.0, 2000.0, 900.0, 0.2, LIMITS)
    scen = Scenario("sortie", ORIGIN, t, np.array([300.0, 300.0]), uav_team=UavTeam((spec,)), wind=wind)
    cp = bezier.polyline_to_chain(np.array([[100.0, 100.0, ALT_M], [100.0, 300.0, ALT_M], [100.0, 500.0, ALT_M]]))
    return scen, UavPath("uav1", cp, 8.0, 30.0, wind, LIMITS), spec


def _document(wind: Wind, relief_m: float = 80.0) -> tuple[dict[str, Any], float]:
    scen, path, spec = _straight_north(wind, relief_m)
    check = check_path(spec, path.control_points_m, FlightRules.from_scenario(scen), scen.terrain, wind)
    assert check.ok, check.problems
    return plan_geojson(scen, [path], [], {}, [check]), check.sortie_time_s


def _uav(doc: dict[str, Any]) -> dict[str, Any]:
    (feature,) = [f for f in doc["features"] if f["properties"]["kind"] == "uav_path"]
    return feature


def test_a_uav_path_carries_its_sortie_consistent_with_its_vertices() -> None:
    doc, sortie_s = _document(Wind(4.0, 0.0))
    assert doc["properties"]["wind"] == {"speed_m_s": 4.0, "from_deg": 0.0}
    feature = _uav(doc)
    p, coords = feature["properties"], feature["geometry"]["coordinates"]
    assert p["launch"] == coords[0][:2] and p["recovery"] == coords[-1][:2]
    assert p["launch"][0] == pytest.approx(p["recovery"][0], abs=1e-7) and p["recovery"][1] > p["launch"][1]
    assert (p["endurance_s"], p["reserve_s"], p["launch_delay_s"]) == (900.0, 180.0, 30.0)
    assert p["sortie_time_s"] == pytest.approx(sortie_s, abs=1e-3)
    assert p["sortie_time_s"] <= p["endurance_s"] - p["reserve_s"]
    assert p["limits"] == {
        "min_turn_radius_m": 0.0, "max_climb_m_s": 2.5, "max_descent_m_s": 1.5, "min_separation_m": 40.0,
        "min_vertical_separation_m": 15.0,
    }  # fmt: skip
    times = np.asarray(p["times_s"])
    assert times[0] == pytest.approx(30.0 + ALT_M / 2.5, abs=1e-3)  # launched at 30 s, climbed to 40 m AGL
    assert np.all(np.diff(times) > 0)
    # the vertices' times and the sortie agree: takeoff + path (to the last vertex) + landing
    assert times[-1] - 30.0 + ALT_M / 1.5 == pytest.approx(p["sortie_time_s"], rel=0.01)


def test_a_head_wind_makes_the_same_path_slower_and_a_tail_wind_faster() -> None:
    calm, calm_s = _document(Wind())
    head, head_s = _document(Wind(4.0, 0.0))  # from the north: against a flight north
    tail, tail_s = _document(Wind(4.0, 180.0))
    assert _uav(head)["geometry"] == _uav(calm)["geometry"] == _uav(tail)["geometry"]
    ends = [_uav(d)["properties"]["times_s"][-1] for d in (tail, calm, head)]
    assert ends[0] < ends[1] < ends[2]
    assert tail_s < calm_s < head_s
    # over gentle terrain (no climb limit binds) the ~400 m path takes 400 / 8 = 50 s in calm air, 400 / (8 - 4)
    # = 100 s against the wind and 400 / 12 = 33 s with it
    gentle = {w: _document(Wind(4.0, w), relief_m=2.0)[1] for w in (0.0, 180.0)}
    gentle_calm = _document(Wind(), relief_m=2.0)[1]
    assert gentle[0.0] - gentle_calm == pytest.approx(50.0, rel=0.02)
    assert gentle_calm - gentle[180.0] == pytest.approx(50.0 / 3.0, rel=0.02)


def test_without_its_check_a_path_is_timed_from_its_own_samples() -> None:
    scen, path, _ = _straight_north(Wind(3.0, 45.0))
    doc, sortie_s = _document(Wind(3.0, 45.0))
    unchecked = plan_geojson(scen, [path], [], {})
    assert _uav(unchecked)["properties"]["sortie_time_s"] == pytest.approx(sortie_s, rel=0.01)


def test_the_sortie_is_read_back_and_older_plans_still_load() -> None:
    doc, _ = _document(Wind(4.0, 0.0))
    plan = read_plan(json.loads(json.dumps(doc)))
    r = plan.uav("uav1")
    p = _uav(doc)["properties"]
    assert plan.wind == Wind(4.0, 0.0)
    assert r.launch_lonlat == tuple(p["launch"]) and r.recovery_lonlat == tuple(p["recovery"])
    assert (r.sortie_time_s, r.endurance_s, r.reserve_s, r.launch_delay_s) == (
        p["sortie_time_s"], 900.0, 180.0, 30.0,
    )  # fmt: skip
    assert r.limits == LIMITS
    old = copy.deepcopy(doc)
    del old["properties"]["wind"]
    for key in ("launch", "recovery", "launch_delay_s", "sortie_time_s", "endurance_s", "reserve_s", "limits"):
        del _uav(old)["properties"][key]
    legacy = read_plan(old)
    r0 = legacy.uav("uav1")
    assert legacy.wind is None and r0.launch_delay_s == 0.0
    assert (r0.launch_lonlat, r0.recovery_lonlat, r0.sortie_time_s, r0.endurance_s, r0.limits) == (None,) * 5
    np.testing.assert_array_equal(r0.times_s, r.times_s)
    for key, value, fragment in (
        ("sortie_time_s", -3.0, "sortie_time_s must be a finite number >= 0"),
        ("launch", [200.0, 10.0], "launch must be a [lon, lat] position"),
        ("limits", {"max_climb_m_s": 0.0}, "max_climb_m_s"),
        ("limits", {"max_bank_deg": 30.0}, "limits must be an object"),
    ):
        bad = copy.deepcopy(doc)
        _uav(bad)["properties"][key] = value
        with pytest.raises(PlanFormatError, match=fragment.replace("[", r"\[").replace("]", r"\]")):
            read_plan(bad)
    bad = copy.deepcopy(doc)
    bad["properties"]["wind"] = {"speed_m_s": -1.0, "from_deg": 0.0}
    with pytest.raises(PlanFormatError, match="wind.speed_m_s"):
        read_plan(bad)


def test_a_planned_team_from_one_staging_point_reports_sorties_that_fit() -> None:
    """Two UAVs launched from one point in a wind: the second launch is staggered, and every path's figures
    agree with the plan (first vertex = launch, last = recovery, sortie within endurance less reserve)."""
    vehicles = [
        {"uav_id": "uav1", "recovery_enu_m": [390.0, 390.0], "endurance_s": 600.0},
        {"uav_id": "uav2", "recovery_enu_m": [10.0, 390.0], "endurance_s": 500.0, "reserve_fraction": 0.3},
    ]
    app = load_config(
        DEFAULT_SCENARIO,
        overrides={
            "scenario": {"staging_enu_m": [10.0, 10.0], "wind_speed_m_s": 3.0, "wind_from_deg": 200.0},
            "lost_person": {"walkers": 300},
            "uav": {"vehicles": vehicles},
        },
    )
    outcome = plan_scenario(planning_inputs(app.scenario), PlanRequest(method="rrt_star"), app.planner)
    doc = json.loads(json.dumps(plan_document(outcome), allow_nan=False))
    assert doc["properties"]["wind"] == {"speed_m_s": 3.0, "from_deg": 200.0}
    features = {f["properties"]["uav_id"]: f for f in doc["features"] if f["properties"]["kind"] == "uav_path"}
    checks = {c.uav_id: c for c in outcome.result.checks}
    for uav_id, reserve in (("uav1", 120.0), ("uav2", 150.0)):
        p, coords = features[uav_id]["properties"], features[uav_id]["geometry"]["coordinates"]
        assert p["launch"] == coords[0][:2] and p["recovery"] == coords[-1][:2]
        assert p["reserve_s"] == pytest.approx(reserve)
        assert p["sortie_time_s"] == pytest.approx(checks[uav_id].sortie_time_s, abs=1e-3)
        assert p["sortie_time_s"] <= p["endurance_s"] - p["reserve_s"] + 1e-3
        assert p["times_s"][0] > p["launch_delay_s"]  # times since the search start, after the takeoff climb
    assert features["uav1"]["properties"]["launch"] == features["uav2"]["properties"]["launch"]
    delays = sorted(f["properties"]["launch_delay_s"] for f in features.values())
    assert delays[0] == 0.0 and delays[1] >= app.scenario.uav_team.launch_interval_s  # one launch point: staggered
