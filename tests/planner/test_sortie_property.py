"""Property: over 100 random incidents (terrain, no-fly zones, wind up to 12 m/s, multirotors and fixed-wing
aircraft with a 60 m turn radius, 1 to 6 UAVs, one staging point or several), every plan the product returns
is a flyable sortie by checks written here, independently of the planner's own: inside the area and the
altitude band, out of every no-fly zone, from launch to recovery, within the endurance less its reserve in the
wind (takeoff and landing included), no turn tighter than the airframe's, no two UAVs too close at the same
time. Each returned plan is then converted into PX4 and ArduPilot mission items, whose own checks (the sortie
timed along the items in the wind, climb and descent, landing at recovery) must pass too. A plan that cannot
be made is refused with a PlannerError naming why; nothing else may escape."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import pytest

from gcs.config.load import load_config
from gcs.mission.plan import convert_plan
from gcs.mission.site import build_site
from gcs.mission.sortie import SortieLimits
from gcs.outputs.plan_geojson import plan_geojson, read_plan
from gcs.planning.run import run_method
from planner import bezier
from planner.context import make_context
from planner.errors import InfeasibleRequestError, PlannerError
from planner.flight import VehicleLimits, Wind
from planner.grid import GridSpec
from planner.lost_person import RingDistanceModel, RingDistanceParams
from planner.params import AdamParams, PlannerParams, PosParams
from planner.plan import PlanResult, UavPath
from planner.scenario import GeoOrigin, NoFlyZone, Scenario, SearchTiming, Sector, UavSpec, UavTeam
from planner.searcher import SearcherParams
from planner.sortie import with_sortie_budgets
from planner.synthetic_terrain import SyntheticTerrainParams, generate_terrain
from planner.world import WorldModel, WorldParams, simulate_world

N_CASES = 100
METHODS = ("parallel_track", "sector_search", "lawnmower", "manual", "expanding_square", "risk", "pos")
FIXED_WING_METHODS = ("parallel_track", "pos")  # the others refuse a turn radius (tested below)
FAST = PlannerParams(
    adam=AdamParams(max_iterations=8, time_budget_s=0.5),
    seed_altitudes_m=(40.0,),
    pos=PosParams(n_particles=300, seed_altitudes_m=(40.0,), seed_time_budget_s=0.3),
)
FIXED_WING = VehicleLimits(min_turn_radius_m=60.0, max_climb_m_s=4.0, max_descent_m_s=4.0)
MULTIROTOR = VehicleLimits()
SIDE_M = 500.0
FIXED_WING_SIDE_M = 1500.0


@dataclass(frozen=True)
class Case:
    world: WorldModel | None  # None: refused before planning (e.g. a wind stronger than the airspeed)
    method: str
    fixed_wing: bool
    wind: Wind
    n_uav: int


def _zones(rng: np.random.Generator, keep_clear: np.ndarray, side_m: float) -> tuple[NoFlyZone, ...]:
    zones: list[NoFlyZone] = []
    for _ in range(int(rng.integers(0, 4))):
        c, r = rng.uniform(60, side_m - 60, 2), float(rng.uniform(15, 45) * side_m / SIDE_M)
        if np.linalg.norm(keep_clear - c, axis=1).min() > r + 30:
            zones.append(NoFlyZone(f"z{len(zones)}", c, r))
    return tuple(zones)


@functools.cache
def make_case(k: int) -> Case:
    rng = np.random.default_rng(7000 + k)
    fixed_wing = bool(rng.random() < 0.3)
    side = FIXED_WING_SIDE_M if fixed_wing else SIDE_M  # a fixed-wing's 60 m turns want room
    grid = GridSpec.from_extent(side, side, side / 50.0)
    relief = float(rng.uniform(0, 40 if fixed_wing else 150))  # fixed-wing: rolling land (steep: climbs refused)
    terrain = generate_terrain(grid, SyntheticTerrainParams(600.0, relief, 3.5, side), rng)
    n_uav = int(rng.integers(1, 7))
    staging = rng.uniform(20, side - 20, 2)
    one_point = rng.random() < 0.6
    launches = [staging if one_point else rng.uniform(20, side - 20, 2) for _ in range(n_uav)]
    lkp = rng.uniform(0.3 * side, 0.7 * side, 2)
    zones = _zones(rng, np.vstack([*launches, lkp]), side)
    limits = FIXED_WING if fixed_wing else MULTIROTOR
    speed = 16.0 if fixed_wing else 8.0
    uavs = tuple(
        UavSpec(f"u{i}", p, p, speed, float("inf"), float(rng.uniform(240, 480)), 0.2, limits)
        for i, p in enumerate(launches)
    )
    box = np.array([[0.0, 0.0], [150.0, 0.0], [150.0, 150.0], [0.0, 150.0]])  # small: its searcher is quick to simulate
    sector = Sector("S", box, np.array([15.0, 15.0]), np.array([135.0, 135.0]), 1, 1.4)
    wind = Wind(float(rng.uniform(0, 12)), float(rng.uniform(0, 360)))
    scenario = Scenario(
        f"prop-{k}", GeoOrigin(45.0, 7.0), terrain, lkp, (sector,), zones,
        UavTeam(uavs, 15.0, 120.0, 60.0), SearchTiming(600.0, 1800.0), wind,
    )  # fmt: skip
    method = FIXED_WING_METHODS[k % 2] if fixed_wing else METHODS[k % len(METHODS)]
    try:
        scenario = with_sortie_budgets(scenario)
    except InfeasibleRequestError as err:
        assert "u0" in str(err) or "u" in err.field or err.field == "wind_speed_m_s", str(err)
        return Case(None, method, fixed_wing, wind, n_uav)
    model = RingDistanceModel(RingDistanceParams((0.05, 0.1, 0.18, 0.4), mobile_time_scale_s=1800.0))
    world = simulate_world(scenario, model, WorldParams(500, 60.0, 1.0, SearcherParams()), rng)
    return Case(world, method, fixed_wing, wind, n_uav)


def _ground_speed(heading: np.ndarray, airspeed: float, wind_xy: np.ndarray) -> np.ndarray:
    """Solve |g d - w| = a for the ground speed g along unit headings d (the larger root, 0 if none)."""
    along = heading @ wind_xy
    disc = along**2 - float(wind_xy @ wind_xy) + airspeed**2
    g = along + np.sqrt(np.maximum(disc, 0.0))
    return np.where((disc > 0) & (g > 0), g, 0.0)


def _timed(world: WorldModel, uav: UavSpec, path: UavPath) -> tuple[np.ndarray, np.ndarray]:
    """Times since launch and AMSL points along the sortie, by this test's own model."""
    s = world.scenario
    pts = bezier.sample_uniform(path.control_points_m, 300)
    z = s.terrain.elevation_at(pts[:, :2]) + pts[:, 2]
    xyz = np.column_stack([pts[:, :2], z])
    step = np.diff(xyz, axis=0)
    ds = np.linalg.norm(step[:, :2], axis=1)
    heading = step[:, :2] / np.maximum(ds, 1e-12)[:, None]
    to = math.radians(s.wind.from_deg + 180.0)
    wind_xy = s.wind.speed_m_s * np.array([math.sin(to), math.cos(to)])
    g = _ground_speed(heading, uav.speed_m_s, wind_xy)
    assert np.all((g > 0) | (ds < 1e-9)), "a leg the wind allows no headway on"
    dt = np.where(ds > 1e-9, ds / np.maximum(g, 1e-12), 0.0)
    lim = uav.limits
    if lim.min_turn_radius_m == 0:
        dt = np.maximum(
            dt, np.maximum(step[:, 2], 0) / lim.max_climb_m_s + np.maximum(-step[:, 2], 0) / lim.max_descent_m_s
        )
    else:
        rate = np.divide(step[:, 2], dt, out=np.zeros_like(dt), where=dt > 1e-9)
        assert rate.max(initial=0) <= lim.max_climb_m_s * 1.02 and -rate.min(initial=0) <= lim.max_descent_m_s * 1.02
    takeoff = pts[0, 2] / lim.max_climb_m_s
    times = takeoff + np.concatenate([[0.0], np.cumsum(dt)])
    ground = [s.terrain.elevation_at(pts[[0], :2])[0], s.terrain.elevation_at(pts[[-1], :2])[0]]
    times = np.concatenate([[0.0], times, [times[-1] + pts[-1, 2] / lim.max_descent_m_s]])
    xyz = np.vstack([[*pts[0, :2], ground[0]], xyz, [*pts[-1, :2], ground[1]]])
    return times, xyz


def _radii(cp: np.ndarray) -> np.ndarray:
    """Circumradius of consecutive sample triples about 2 m apart."""
    p = bezier.sample_uniform(cp, 200)[:, :2]
    a, b, c = p[:-2], p[1:-1], p[2:]
    ab, bc, ca = (np.linalg.norm(x, axis=1) for x in (b - a, c - b, a - c))
    cross = np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    ok = (ab > 0.5) & (bc > 0.5)
    return np.where(ok & (cross > 1e-12), ab * bc * ca / np.maximum(2 * cross, 1e-300), np.inf)[ok]


def _check_plan(world: WorldModel, plan: PlanResult) -> None:
    s = world.scenario
    team = s.uav_team
    tracks = []
    for uav, path in zip(team.uavs, plan.uav_paths, strict=True):
        cp = path.control_points_m
        pts = bezier.sample_uniform(cp, 300)
        x0, x1, y0, y1 = s.grid.extent_m
        assert np.all((pts[:, 0] >= x0) & (pts[:, 0] <= x1) & (pts[:, 1] >= y0) & (pts[:, 1] <= y1)), uav.uav_id
        assert team.alt_min_agl_m - 1e-6 <= pts[:, 2].min() and pts[:, 2].max() <= team.alt_max_agl_m + 1e-6
        for z in s.no_fly_zones:
            assert np.linalg.norm(pts[:, :2] - z.centre_enu_m, axis=1).min() > z.radius_m, (uav.uav_id, z.zone_id)
        assert np.allclose(cp[0, :2], uav.start_enu_m) and np.allclose(cp[-1, :2], uav.end_enu_m)
        times, xyz = _timed(world, uav, path)
        assert times[-1] <= uav.endurance_s * (1 - uav.reserve_fraction) * 1.005, (uav.uav_id, times[-1])
        if uav.limits.min_turn_radius_m > 0:
            assert _radii(cp).min(initial=np.inf) >= 0.97 * uav.limits.min_turn_radius_m, uav.uav_id
        tracks.append((path.launch_delay_s + times, xyz, uav.limits))
    _check_separation(tracks)
    _check_mission_items(world, plan)


@functools.cache
def _mission_params():  # type: ignore[no-untyped-def]
    return load_config().mission


def _check_mission_items(world: WorldModel, plan: PlanResult) -> None:
    """The plan converted as ``sar-gcs mission`` does, every vehicle's items checked (a MissionError fails)."""
    s = world.scenario
    doc = read_plan(plan_geojson(s, list(plan.uav_paths), [], {}, plan.checks))
    site = build_site(doc, _mission_params(), lambda _frame, _datum: s.terrain)
    uavs = s.uav_team.uavs
    autopilots = {u.uav_id: ("px4", "ardupilot")[i % 2] for i, u in enumerate(uavs)}
    sorties = {u.uav_id: SortieLimits(u.endurance_s, u.reserve_fraction, u.limits, s.wind) for u in uavs}
    flying = [p.uav_id for p in plan.uav_paths if np.ptp(p.control_points_m[:, :2], axis=0).max() > 1.0]
    missions = convert_plan(doc, site, _mission_params(), autopilots, only=flying, sorties=sorties)
    assert [m.uav_id for m in missions] == flying  # (a path that goes nowhere has no mission to fly)


def _check_separation(tracks: list[tuple[np.ndarray, np.ndarray, VehicleLimits]]) -> None:
    for i in range(len(tracks)):
        for j in range(i + 1, len(tracks)):
            (ta, pa, la), (tb, pb, lb) = tracks[i], tracks[j]
            lo, hi = max(ta[0], tb[0]), min(ta[-1], tb[-1])
            if hi <= lo:
                continue
            t = np.linspace(lo, hi, int((hi - lo) / 0.5) + 2)
            a = np.column_stack([np.interp(t, ta, pa[:, k]) for k in range(3)])
            b = np.column_stack([np.interp(t, tb, pb[:, k]) for k in range(3)])
            close = np.linalg.norm(a[:, :2] - b[:, :2], axis=1) < 0.95 * max(la.min_separation_m, lb.min_separation_m)
            layered = np.abs(a[:, 2] - b[:, 2]) >= 0.95 * max(
                la.min_vertical_separation_m, lb.min_vertical_separation_m
            )
            assert not np.any(close & ~layered), (i, j, float(t[np.argmax(close & ~layered)]))


_PLANS: dict[int, PlanResult | None] = {}


def _plan(case: Case, k: int) -> PlanResult | None:
    """The product's plan for ``case``, or None where it refuses (with a PlannerError that says why)."""
    if k not in _PLANS:
        _PLANS[k] = _plan_once(case, k)
    return _PLANS[k]


def _plan_once(case: Case, k: int) -> PlanResult | None:
    if case.world is None:
        return None
    try:
        return run_method(make_context(case.world, FAST), case.method, np.random.default_rng(k))
    except PlannerError as err:
        assert str(err), "a refusal must say why"
        return None


@pytest.mark.parametrize("block", range(10))
def test_every_returned_plan_is_a_flyable_sortie(block: int) -> None:
    for k in range(block * N_CASES // 10, (block + 1) * N_CASES // 10):
        case = make_case(k)
        plan = _plan(case, k)
        if plan is not None and case.world is not None:
            _check_plan(case.world, plan)


def test_most_multirotor_incidents_in_a_flyable_wind_are_planned() -> None:
    cases = [(k, make_case(k)) for k in range(N_CASES)]
    chosen = [
        (k, c) for k, c in cases if not c.fixed_wing and c.wind.speed_m_s < 6.0 and c.method not in ("risk", "pos")
    ]
    planned = sum(_plan(c, k) is not None for k, c in chosen[:12])
    assert len(chosen) >= 8 and planned / min(len(chosen), 12) >= 0.6, (planned, len(chosen))


def test_fixed_wing_teams_are_planned_by_the_parallel_track_and_pos_and_refused_by_the_rest() -> None:
    fixed = [(k, c) for k, c in ((k, make_case(k)) for k in range(N_CASES)) if c.fixed_wing and c.world is not None]
    planned = sum(_plan(c, k) is not None for k, c in fixed)
    assert len(fixed) >= 15 and planned / len(fixed) >= 0.5, (planned, len(fixed))
    k, case = fixed[0]
    assert case.world is not None
    for method in ("risk", "expanding_square", "lawnmower", "manual"):
        with pytest.raises(InfeasibleRequestError, match="cannot plan such turns yet"):
            run_method(make_context(case.world, FAST), method, np.random.default_rng(k))


def test_the_case_generator_covers_the_issue_s_ranges() -> None:
    cases = [make_case(k) for k in range(N_CASES)]
    winds = [c.wind.speed_m_s for c in cases]
    assert max(winds) > 11.0 and min(winds) < 1.0
    assert {c.n_uav for c in cases} == {1, 2, 3, 4, 5, 6}
    assert 15 <= sum(c.fixed_wing for c in cases) <= 45
