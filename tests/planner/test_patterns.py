"""The classic search patterns as team planners: safety, budgets, geometry at the swath spacing, team splits.

Geometry is measured on the produced chains: their joints are the (detoured, subdivided) route points,
so straight runs of joints are the lanes and legs that were flown.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from planner import bezier
from planner.context import PlanningContext, make_context
from planner.errors import InvalidScenarioError
from planner.grid import GridSpec
from planner.lost_person import RingDistanceModel, RingDistanceParams
from planner.params import PlannerParams
from planner.pattern_fit import datum_enu_m, pattern_area, swath_spacing_m
from planner.pattern_lanes import plan_parallel_track, survey_areas_enu_m
from planner.pattern_radial import plan_sector_search
from planner.patterns import PATTERNS, pattern_variants, plan_pattern, sweep_pattern
from planner.plan import PlanResult
from planner.safety import budget_cap_m
from planner.scenario import GeoOrigin, NoFlyZone, Scenario, SearchTiming, Sector, UavSpec, UavTeam
from planner.searcher import SearcherParams
from planner.synthetic_terrain import SyntheticTerrainParams, generate_terrain
from planner.world import WorldModel, WorldParams, simulate_world

PARAMS = PlannerParams(seed_altitudes_m=(40.0,))
ALT_M = 50.0
DATUM = np.array([300.0, 200.0])
ZONE = NoFlyZone("z", np.array([420.0, 260.0]), 30.0)
WEST = np.array([[0.0, 0.0], [300.0, 0.0], [300.0, 400.0], [0.0, 400.0]])
EAST = WEST + np.array([300.0, 0.0])


def _uavs(budget_m: float, n: int = 2) -> tuple[UavSpec, ...]:
    ends = [((20.0, 20.0), (20.0, 380.0)), ((580.0, 20.0), (580.0, 380.0)), ((300.0, 20.0), (300.0, 380.0))]
    return tuple(UavSpec(f"u{k}", np.array(s), np.array(e), 10.0, budget_m) for k, (s, e) in enumerate(ends[:n]))


@pytest.fixture(scope="module")
def world() -> WorldModel:
    """600 m x 400 m (wider than tall), LKP in the middle, a west and an east sector, two UAVs."""
    grid = GridSpec.from_extent(600.0, 400.0, 20.0)
    terrain = generate_terrain(grid, SyntheticTerrainParams(500.0, 40.0, 3.4, 400.0), np.random.default_rng(5))
    sectors = (
        Sector("W", WEST, np.array([10.0, 10.0]), np.array([290.0, 390.0]), 1, 1.4),
        Sector("E", EAST, np.array([590.0, 10.0]), np.array([310.0, 390.0]), 1, 1.4),
    )
    team = UavTeam(_uavs(2000.0))
    scenario = Scenario(
        "patterns", GeoOrigin(45.0, 7.0), terrain, DATUM, sectors, (), team, SearchTiming(600.0, 1200.0)
    )
    model = RingDistanceModel(RingDistanceParams((0.05, 0.1, 0.18, 0.4), mobile_time_scale_s=1800.0))
    return simulate_world(scenario, model, WorldParams(1500, 60.0, 1.0, SearcherParams()), np.random.default_rng(5))


def _ctx(world: WorldModel, budget_m: float = 2000.0, zones: tuple[NoFlyZone, ...] = (), n: int = 2) -> PlanningContext:
    team = replace(world.scenario.uav_team, uavs=_uavs(budget_m, n))
    return make_context(replace(world, scenario=replace(world.scenario, uav_team=team, no_fly_zones=zones)), PARAMS)


@pytest.fixture(scope="module")
def open_ctx(world: WorldModel) -> PlanningContext:
    return _ctx(world)


def _joints(plan: PlanResult, k: int) -> np.ndarray:
    return np.asarray(plan.uav_paths[k].control_points_m[::3])


def _runs(points: np.ndarray) -> list[np.ndarray]:
    """Maximal straight runs of consecutive ``(m, 2+)`` points, each a ``(2, 2)`` pair of its ends."""
    xy = points[:, :2]
    d = np.diff(xy, axis=0)
    u = d / np.maximum(np.linalg.norm(d, axis=1), 1e-12)[:, None]
    runs, first = [], 0
    for i in range(1, len(d) + 1):
        if i == len(d) or np.linalg.norm(u[i] - u[first]) > 1e-6:
            runs.append(np.stack([xy[first], xy[i]]))
            first = i
    return runs


def _lines(plan: PlanResult, k: int, axis: int, min_length_m: float = 20.0) -> np.ndarray:
    """Sorted distinct positions across ``axis`` of UAV ``k``'s runs along it (axis 0: east-west runs, their y)."""
    runs = [r for r in _runs(_joints(plan, k)) if abs(r[1, 1 - axis] - r[0, 1 - axis]) < 1e-6]
    return np.unique(np.round([r[0, 1 - axis] for r in runs if np.ptp(r[:, axis]) > min_length_m], 6))


@pytest.mark.parametrize("name", PATTERNS)
@pytest.mark.parametrize("alt_agl_m", [ALT_M, 500.0])
def test_every_pattern_flies_start_to_end_within_budget_outside_zones_at_its_altitude(
    world: WorldModel, name: str, alt_agl_m: float
) -> None:
    ctx = _ctx(world, 2000.0, (ZONE,))
    plan = plan_pattern(ctx, name, alt_agl_m, np.random.default_rng(1))
    h = min(alt_agl_m, ctx.rules.alt_max_agl_m)  # clipped to the band
    assert plan.method == name and len(plan.checks) == 2
    for path, check, uav in zip(plan.uav_paths, plan.checks, ctx.world.scenario.uav_team.uavs, strict=True):
        assert check.ok, check.problems
        assert check.length_m <= budget_cap_m(uav.path_length_budget_m)
        pts = bezier.sample_uniform(path.control_points_m, 200)
        assert np.linalg.norm(pts[:, :2] - ZONE.centre_enu_m, axis=1).min() > ZONE.radius_m
        assert np.allclose(pts[0, :2], uav.start_enu_m) and np.allclose(pts[-1, :2], uav.end_enu_m)
        assert np.all(path.control_points_m[:, 2] == h)  # level at the requested altitude, lanes included
        assert bezier.is_c1(path.control_points_m)


@pytest.mark.parametrize("name", PATTERNS)
def test_every_pattern_uses_its_budget_when_the_area_is_not_covered(open_ctx: PlanningContext, name: str) -> None:
    plan = plan_pattern(open_ctx, name, ALT_M, np.random.default_rng(0))
    for check, uav in zip(plan.checks, open_ctx.world.scenario.uav_team.uavs, strict=True):
        cap = budget_cap_m(uav.path_length_budget_m)
        assert 0.98 * cap <= check.length_m <= cap


@pytest.mark.parametrize(("direction_deg", "axis"), [(None, 0), (90.0, 1)])
def test_parallel_track_lanes_are_one_swath_apart_in_disjoint_strips(
    open_ctx: PlanningContext, direction_deg: float | None, axis: int
) -> None:
    """Default lanes run east-west (the area is wider than tall); the team's lanes are one evenly spaced set."""
    plan = plan_parallel_track(open_ctx, ALT_M, np.random.default_rng(0), lane_direction_deg=direction_deg)
    s = swath_spacing_m(open_ctx, ALT_M)
    strips = [_lines(plan, k, axis, min_length_m=100.0) for k in range(2)]
    assert all(len(lanes) >= 2 for lanes in strips)
    assert strips[0].max() < strips[1].min() or strips[1].max() < strips[0].min()  # disjoint, contiguous strips
    team = np.sort(np.concatenate(strips))
    assert np.allclose(np.diff(team), s)
    assert abs(0.5 * (team[0] + team[-1]) - DATUM[1 - axis]) < 1e-6  # the box is centred on the datum


def test_parallel_track_box_grows_with_the_budget(world: WorldModel, open_ctx: PlanningContext) -> None:
    def lane_metres(plan: PlanResult) -> float:
        runs = [r for k in range(2) for r in _runs(_joints(plan, k)) if abs(r[1, 1] - r[0, 1]) < 1e-6]
        return float(sum(np.ptp(r[:, 0]) for r in runs))

    small = plan_parallel_track(open_ctx, ALT_M, np.random.default_rng(0))
    large = plan_parallel_track(_ctx(world, 2600.0), ALT_M, np.random.default_rng(0))
    assert lane_metres(large) > lane_metres(small) + 500.0


def test_expanding_squares_interleave_one_swath_apart(open_ctx: PlanningContext) -> None:
    """Passes on the area's edge (where a spiral outgrows the area and is held inside it) are left out."""
    plan = plan_pattern(open_ctx, "expanding_square", ALT_M, np.random.default_rng(0))
    s = swath_spacing_m(open_ctx, ALT_M)
    area = pattern_area(open_ctx)
    for axis in (0, 1):
        edges = (area[:, 1 - axis].min(), area[:, 1 - axis].max())
        passes = [p[(p > edges[0] + 1e-6) & (p < edges[1] - 1e-6)] for p in (_lines(plan, k, axis) for k in range(2))]
        assert all(len(p) >= 2 for p in passes)
        team = np.concatenate(passes)
        assert len(np.unique(np.round(team, 6))) == len(team)  # no pass flown by both UAVs
        steps = (team - team.min()) / s
        assert np.allclose(steps, np.round(steps))  # every pass on the team's grid, one swath apart
        for own in passes:
            assert np.allclose(np.diff(own) / (2 * s), np.round(np.diff(own) / (2 * s)))  # each UAV's step n S


def test_expanding_square_legs_grow_s_s_2s_2s_and_more_with_budget(
    world: WorldModel, open_ctx: PlanningContext
) -> None:
    step = 2 * swath_spacing_m(open_ctx, ALT_M)  # two UAVs: each spiral's step is n S

    def legs(plan: PlanResult) -> list[float]:
        runs = _runs(_joints(plan, 0))[1:-1]  # without the transits from the start and to the end
        return [float(np.linalg.norm(r[1] - r[0])) for r in runs]

    small = legs(plan_pattern(open_ctx, "expanding_square", ALT_M, np.random.default_rng(0)))
    large = legs(plan_pattern(_ctx(world, 2600.0), "expanding_square", ALT_M, np.random.default_rng(0)))
    expected = step * np.array([1, 1, 2, 2, 3, 3])
    assert np.allclose(small[:4], expected[:4])
    assert small[4] <= expected[4] + 1e-6
    assert len(large) > len(small)


def _rim(plan: PlanResult, k: int) -> tuple[float, np.ndarray]:
    """Radius and bearings (deg) of UAV ``k``'s star corners: its joints farthest from the datum."""
    runs = _runs(_joints(plan, k))[1:-1]
    pts = np.vstack([r for r in runs])
    dist = np.linalg.norm(pts - DATUM, axis=1)
    rim = pts[dist > dist.max() - 1e-6]
    bearings = np.degrees(np.arctan2(rim[:, 0] - DATUM[0], rim[:, 1] - DATUM[1])) % 360.0
    return float(dist.max()), np.unique(np.round(bearings, 6))


def test_sector_search_stars_pass_the_datum_on_distinct_bearings(world: WorldModel, open_ctx: PlanningContext) -> None:
    plan = plan_sector_search(open_ctx, ALT_M, np.random.default_rng(0))
    radius, bearings = zip(*(_rim(plan, k) for k in range(2)), strict=True)
    for k, b in enumerate(bearings):
        assert len(b) == 6 and np.allclose(b % 60.0, 30.0 * k)  # IAMSAR: six radials 60 deg apart, rotated by k 60/n
    for k in range(2):
        joints = _joints(plan, k)[:, :2]
        assert (np.linalg.norm(joints - DATUM, axis=1) < 1e-6).sum() >= 4  # flown through the datum
    larger = plan_sector_search(_ctx(world, 2600.0), ALT_M, np.random.default_rng(0))
    assert all(_rim(larger, k)[0] > radius[k] + 30.0 for k in range(2))


def test_lawnmower_gives_each_uav_its_own_sector_with_lanes_one_swath_apart(
    world: WorldModel, open_ctx: PlanningContext
) -> None:
    plan = plan_pattern(open_ctx, "lawnmower", ALT_M, np.random.default_rng(0))
    s = swath_spacing_m(open_ctx, ALT_M)
    for k, sector in enumerate((WEST, EAST)):  # u0 starts and ends in the west, u1 in the east
        lanes = _lines(plan, k, axis=1, min_length_m=300.0)  # lanes run north-south, the sectors' long axis
        assert len(lanes) >= 3 and np.allclose(np.diff(lanes), s)
        assert sector[:, 0].min() < lanes.min() and lanes.max() < sector[:, 0].max()
    larger = plan_pattern(_ctx(world, 2600.0), "lawnmower", ALT_M, np.random.default_rng(0))
    assert len(_lines(larger, 0, axis=1, min_length_m=300.0)) > len(_lines(plan, 0, axis=1, min_length_m=300.0))


def test_lawnmower_splits_the_area_when_uavs_outnumber_sectors(world: WorldModel) -> None:
    ctx = _ctx(world, 2000.0, n=3)
    areas = survey_areas_enu_m(ctx)
    spans = sorted((float(a[:, 1].min()), float(a[:, 1].max())) for a in areas)  # wide area: bands along y
    assert len(areas) == 3 and all(lo_next >= hi for (_, hi), (lo_next, _) in zip(spans[:-1], spans[1:], strict=True))
    plan = plan_pattern(ctx, "lawnmower", ALT_M, np.random.default_rng(0))
    for k, area in enumerate(areas):
        lanes = _lines(plan, k, axis=0, min_length_m=300.0)
        assert len(lanes) >= 1 and area[:, 1].min() < lanes.min() and lanes.max() < area[:, 1].max()


def test_patterns_are_deterministic_with_a_seeded_rng(world: WorldModel) -> None:
    ctx = _ctx(world, 2000.0, (ZONE,))
    for name in PATTERNS:
        a = plan_pattern(ctx, name, ALT_M, np.random.default_rng(3))
        b = plan_pattern(ctx, name, ALT_M, np.random.default_rng(3))
        for pa, pb in zip(a.uav_paths, b.uav_paths, strict=True):
            assert np.array_equal(pa.control_points_m, pb.control_points_m)


def test_centroid_datum_is_the_probability_weighted_centre_of_the_heatmap(open_ctx: PlanningContext) -> None:
    hm = open_ctx.heatmap
    xx, yy = np.meshgrid(hm.grid.x_centres_m(), hm.grid.y_centres_m())
    expected = np.array([(hm.probability * xx).sum(), (hm.probability * yy).sum()]) / hm.probability.sum()
    assert np.allclose(datum_enu_m(open_ctx, "centroid"), expected)
    assert np.allclose(datum_enu_m(open_ctx, "lkp"), DATUM)
    plan = plan_pattern(open_ctx, "parallel_track", ALT_M, np.random.default_rng(0), datum="centroid")
    team = np.sort(np.concatenate([_lines(plan, k, 0, min_length_m=100.0) for k in range(2)]))
    assert abs(0.5 * (team[0] + team[-1]) - expected[1]) < 1e-6


def test_unknown_pattern_or_datum_is_refused_with_the_field_named(open_ctx: PlanningContext) -> None:
    with pytest.raises(InvalidScenarioError) as err:
        plan_pattern(open_ctx, "zigzag", ALT_M, np.random.default_rng(0))
    assert err.value.field == "pattern" and "parallel_track" in str(err.value)
    with pytest.raises(InvalidScenarioError) as err:
        plan_pattern(open_ctx, "expanding_square", ALT_M, np.random.default_rng(0), datum="nowhere")
    assert err.value.field == "pattern.datum"


def test_pattern_variants_clip_altitudes_and_vary_only_what_applies(open_ctx: PlanningContext) -> None:
    alts = (10.0, 60.0, 200.0, 300.0)
    parallel = pattern_variants(open_ctx, "parallel_track", alts)
    assert sorted({v.alt_agl_m for v in parallel}) == [15.0, 60.0, 120.0]
    assert len(parallel) == 3 * 2 * 3  # altitudes x datums x aspects
    assert len(pattern_variants(open_ctx, "sector_search", alts)) == 3 * 2 * 3  # x star sets
    assert len(pattern_variants(open_ctx, "expanding_square", alts)) == 3 * 2
    assert len(pattern_variants(open_ctx, "lawnmower", alts)) == 3
    results = sweep_pattern(open_ctx, "lawnmower", np.random.default_rng(0), altitudes_m=(40.0, 80.0))
    assert [v.alt_agl_m for v, _ in results] == [40.0, 80.0]
    for v, plan in results:
        assert all(np.all(p.control_points_m[:, 2] == v.alt_agl_m) for p in plan.uav_paths)
