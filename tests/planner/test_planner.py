"""The team planner end to end on small scenarios: safety on the final output, budgets, risk, errors."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from planner import bezier
from planner.baselines import plan_lawnmower, plan_manual, plan_no_uav, plan_rrt_star
from planner.context import make_context
from planner.errors import InfeasibleRequestError
from planner.grid import GridSpec
from planner.lost_person import RingDistanceModel, RingDistanceParams
from planner.params import AdamParams, PlannerParams
from planner.pipeline import plan_search
from planner.scenario import GeoOrigin, NoFlyZone, Scenario, SearchTiming, Sector, UavSpec, UavTeam
from planner.searcher import SearcherParams
from planner.synthetic_terrain import SyntheticTerrainParams, generate_terrain
from planner.world import WorldModel, WorldParams, simulate_world

FAST = PlannerParams(adam=AdamParams(max_iterations=25, time_budget_s=2.0), seed_altitudes_m=(40.0,))


def small_world(seed: int, zones: tuple[NoFlyZone, ...] = (), budget_m: float = 900.0) -> WorldModel:
    grid = GridSpec.from_extent(300.0, 300.0, 10.0)
    terrain = generate_terrain(grid, SyntheticTerrainParams(500.0, 60.0, 3.4, 400.0), np.random.default_rng(seed))
    box = np.array([[0.0, 0.0], [300.0, 0.0], [300.0, 300.0], [0.0, 300.0]])
    sector = Sector("S", box, np.array([10.0, 10.0]), np.array([290.0, 290.0]), 1, 1.4, lanes_per_searcher=3)
    uavs = (
        UavSpec("a", np.array([10.0, 10.0]), np.array([290.0, 290.0]), 8.0, budget_m),
        UavSpec("b", np.array([290.0, 10.0]), np.array([10.0, 290.0]), 8.0, budget_m),
    )
    scenario = Scenario(
        f"small-{seed}", GeoOrigin(45.0, 7.0), terrain, np.array([150.0, 150.0]), (sector,), zones,
        UavTeam(uavs, 15.0, 120.0, 60.0), SearchTiming(600.0, 1200.0),
    )  # fmt: skip
    model = RingDistanceModel(RingDistanceParams((0.05, 0.1, 0.18, 0.4), mobile_time_scale_s=1800.0))
    return simulate_world(scenario, model, WorldParams(3000, 60.0, 1.0, SearcherParams()), np.random.default_rng(seed))


def _random_zones(rng: np.random.Generator) -> tuple[NoFlyZone, ...]:
    zones = []
    while len(zones) < rng.integers(1, 4):
        c = rng.uniform(40, 260, 2)
        r = float(rng.uniform(15, 40))
        ends = np.array([[10.0, 10.0], [290.0, 290.0], [290.0, 10.0], [10.0, 290.0]])
        if np.linalg.norm(ends - c, axis=1).min() > r + 20:
            zones.append(NoFlyZone(f"z{len(zones)}", c, r))
    return tuple(zones)


def _independent_check(world: WorldModel, control_points: np.ndarray, uav: UavSpec) -> None:
    """Safety of a returned path, checked with geometry of the test's own (dense uniform sampling)."""
    pts = bezier.sample_uniform(control_points, 4000)
    for z in world.scenario.no_fly_zones:
        assert np.linalg.norm(pts[:, :2] - z.centre_enu_m, axis=1).min() > z.radius_m, (uav.uav_id, z.zone_id)
    assert pts[:, 2].min() >= world.scenario.uav_team.alt_min_agl_m - 1e-9  # height above the terrain
    assert pts[:, 2].max() <= world.scenario.uav_team.alt_max_agl_m + 1e-9
    z_amsl = world.scenario.terrain.elevation_at(pts[:, :2]) + pts[:, 2]
    flown = np.linalg.norm(np.diff(np.column_stack([pts[:, :2], z_amsl]), axis=0), axis=1).sum()
    assert flown <= uav.path_length_budget_m + 0.5
    assert np.allclose(pts[0, :2], uav.start_enu_m) and np.allclose(pts[-1, :2], uav.end_enu_m)
    assert bezier.is_c1(control_points)


@pytest.mark.parametrize("seed", range(6))
def test_no_plan_enters_a_no_fly_zone_or_breaks_altitude_or_budget(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    world = small_world(seed, _random_zones(rng), budget_m=float(rng.uniform(600, 1200)))
    ctx = make_context(world, FAST)
    risk, _ = plan_search(world, FAST, np.random.default_rng(seed), context=ctx)
    baselines = [
        plan_manual(ctx, np.random.default_rng(seed)),
        plan_rrt_star(ctx, np.random.default_rng(seed)),
        plan_lawnmower(
            ctx, np.random.default_rng(seed), {u.uav_id: u.path_length_budget_m for u in world.scenario.uav_team.uavs}
        ),
    ]
    for plan in [risk, *baselines]:
        for path, uav in zip(plan.uav_paths, world.scenario.uav_team.uavs, strict=True):
            _independent_check(world, path.control_points_m, uav)


def test_optimiser_lowers_the_risk_of_its_seed_and_beats_the_baselines() -> None:
    world = small_world(7, (NoFlyZone("z", np.array([200.0, 120.0]), 30.0),))
    params = replace(FAST, adam=AdamParams(max_iterations=60, time_budget_s=5.0))
    ctx = make_context(world, params)
    no_uav = plan_no_uav(ctx)
    start, _ = plan_search(
        world, replace(params, adam=AdamParams(max_iterations=0)), np.random.default_rng(0), context=ctx
    )
    best, _ = plan_search(world, params, np.random.default_rng(0), context=ctx)
    assert best.iterations > 0
    assert best.risk < start.risk < no_uav.risk
    assert best.risk < plan_rrt_star(ctx, np.random.default_rng(0)).risk


def test_lawnmower_flies_as_far_as_the_plan_it_is_compared_with() -> None:
    world = small_world(3)
    ctx = make_context(world, FAST)
    targets = {"a": 700.0, "b": 850.0}
    plan = plan_lawnmower(ctx, np.random.default_rng(0), targets)
    for check in plan.checks:
        assert targets[check.uav_id] - 40.0 <= check.length_m <= targets[check.uav_id]
        assert check.min_alt_agl_m == pytest.approx(60.0)


def test_end_point_inside_a_no_fly_zone_is_refused_with_the_field_named() -> None:
    world = small_world(1, (NoFlyZone("z", np.array([285.0, 285.0]), 20.0),))
    with pytest.raises(InfeasibleRequestError) as err:
        make_context(world, FAST)
    assert err.value.field == "uav.vehicles[0].end_enu_m"
    assert "'a'" in str(err.value)


def test_budget_shorter_than_the_straight_line_is_refused() -> None:
    world = small_world(2, budget_m=300.0)
    with pytest.raises(InfeasibleRequestError) as err:
        make_context(world, FAST)
    assert err.value.field == "uav.vehicles[0].path_length_budget_m"
    assert "396 m straight line" in str(err.value)
