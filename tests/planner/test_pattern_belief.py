"""The belief-shaped parallel track (a seed of the POS planner) and the POS planner's hold-out.

The lanes must go where the belief is, one swath apart, fill each UAV's budget and keep out of no-fly zones;
the hold-out must refuse an "optimised" plan that is no better than its seed on a fresh draw of particles.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import torch

from planner.context import PlanningContext, make_context
from planner.grid import GridSpec
from planner.lost_person import RingDistanceModel, RingDistanceParams
from planner.params import DetectionModel, PlannerParams
from planner.pattern_belief import DensityRows, flyable, plan_belief_track, region_lanes, split_strips
from planner.pattern_fit import swath_spacing_m
from planner.pattern_lanes import plan_parallel_track
from planner.pos import Particles
from planner.pos_planner import TeamPos, _holds_out, pos_particles
from planner.safety import FlightRules, budget_cap_m
from planner.scenario import GeoOrigin, NoFlyZone, Scenario, SearchTiming, Sector, UavSpec, UavTeam
from planner.searcher import SearcherParams
from planner.synthetic_terrain import SyntheticTerrainParams, generate_terrain
from planner.world import WorldModel, WorldParams, simulate_world

PARAMS = PlannerParams(seed_altitudes_m=(40.0,))
LKP = np.array([300.0, 200.0])
BLOB = np.array([150.0, 300.0])  # where most of the belief is: 180 m from the LKP
BUDGET_M = 2000.0


def _uavs(n: int = 2) -> tuple[UavSpec, ...]:
    """``n`` UAVs launching from and landing at one staging point on the south edge."""
    staging = np.array([300.0, 10.0])
    return tuple(UavSpec(f"u{k}", staging.copy(), staging.copy(), 10.0, BUDGET_M) for k in range(n))


@pytest.fixture(scope="module")
def world() -> WorldModel:
    grid = GridSpec.from_extent(600.0, 400.0, 20.0)
    terrain = generate_terrain(grid, SyntheticTerrainParams(500.0, 40.0, 3.4, 400.0), np.random.default_rng(5))
    west = np.array([[0.0, 0.0], [300.0, 0.0], [300.0, 400.0], [0.0, 400.0]])
    sectors = (Sector("W", west, np.array([10.0, 10.0]), np.array([290.0, 390.0]), 1, 1.4),)
    scenario = Scenario(
        "belief", GeoOrigin(45.0, 7.0), terrain, LKP, sectors, (), UavTeam(_uavs()), SearchTiming(600.0, 1200.0)
    )
    model = RingDistanceModel(RingDistanceParams((0.05, 0.1, 0.18, 0.4), mobile_time_scale_s=1800.0))
    return simulate_world(scenario, model, WorldParams(1500, 60.0, 1.0, SearcherParams()), np.random.default_rng(5))


def _ctx(world: WorldModel, zones: tuple[NoFlyZone, ...] = ()) -> PlanningContext:
    return make_context(replace(world, scenario=replace(world.scenario, no_fly_zones=zones)), PARAMS)


def _blob_particles(n: int = 2000, seed: int = 3) -> Particles:
    """80 % of the mass standing within about 60 m of ``BLOB``, 20 % anywhere in the area."""
    rng = np.random.default_rng(seed)
    k = int(0.8 * n)
    blob = BLOB + rng.normal(0.0, 40.0, (k, 2))
    rest = rng.uniform([0.0, 0.0], [600.0, 400.0], (n - k, 2))
    xy = np.clip(np.vstack([blob, rest]), [1.0, 1.0], [599.0, 399.0])
    return Particles(
        np.array([0.0]),
        torch.tensor(xy[None]),
        torch.full((n,), 1.0 / n, dtype=torch.float64),
        torch.zeros(n, dtype=torch.float64),
    )


def _lanes_of(plan_cp: np.ndarray, spacing_m: float) -> list[float]:
    """The y of every straight east-west run of joints at least two swaths long (the lanes flown)."""
    joints = plan_cp[::3, :2]
    ys, run = [], [joints[0]]
    for p in joints[1:]:
        if abs(p[1] - run[-1][1]) < 0.5:
            run.append(p)
            continue
        if abs(run[-1][0] - run[0][0]) > 2.0 * spacing_m:
            ys.append(round(float(run[0][1]), 1))
        run = [p]
    return sorted(set(ys))


def test_the_lanes_lie_over_the_belief_one_swath_apart_and_fill_every_budget(world: WorldModel) -> None:
    ctx = _ctx(world)
    particles = _blob_particles()
    plan = plan_belief_track(ctx, particles, 40.0, np.random.default_rng(0), direction_deg=0.0)
    spacing = swath_spacing_m(ctx, 40.0)
    lanes = sorted({y for p in plan.uav_paths for y in _lanes_of(p.control_points_m, spacing)})
    assert len(lanes) >= 3
    gaps = np.diff(lanes)
    assert np.all(np.isclose(gaps % spacing, 0.0, atol=1.0) | np.isclose(gaps % spacing, spacing, atol=1.0))
    assert min(abs(y - BLOB[1]) for y in lanes) < spacing  # a lane runs through the blob
    for c in plan.checks:
        assert c.ok
        assert c.length_m >= 0.97 * budget_cap_m(BUDGET_M)
    team = TeamPos(ctx, particles)
    box = plan_parallel_track(ctx, 40.0, np.random.default_rng(0), "lkp")
    mine, theirs = (
        team.of([p.control_points_m for p in plan.uav_paths]),
        team.of([p.control_points_m for p in box.uav_paths]),
    )
    assert mine > 1.1 * theirs  # the box on the LKP misses part of the blob


def test_each_row_is_flown_from_its_first_region_cell_to_its_last() -> None:
    density = np.zeros((4, 6))
    density[1, [1, 4]] = 5.0  # a gap in the row is flown over
    density[2, 2] = 3.0
    density[3, 0] = 0.1  # too light for three cells
    rows = DensityRows(density, np.array([1.0, 0.0]), np.array([0.0, 1.0]), 0.0, 0.0, 10.0)
    area = np.array([[0.0, 0.0], [60.0, 0.0], [60.0, 40.0], [0.0, 40.0]])
    lanes = region_lanes(rows, 3, area)
    assert len(lanes) == 2
    assert np.allclose(lanes[0], [[10.0, 15.0], [50.0, 15.0]])
    assert np.allclose(lanes[1], [[20.0, 25.0], [30.0, 25.0]])


def test_lane_ends_are_pulled_out_of_no_fly_zones_and_lanes_inside_one_dropped() -> None:
    rules = FlightRules((0.0, 600.0, 0.0, 400.0), np.array([[100.0, 100.0]]), np.array([30.0]), 30.0, 120.0, 5.0)
    through = np.array([[0.0, 100.0], [110.0, 100.0]])  # ends inside the zone
    inside = np.array([[90.0, 100.0], [110.0, 100.0]])
    clear = np.array([[0.0, 300.0], [500.0, 300.0]])
    out = flyable([through, inside, clear], rules)
    assert len(out) == 2
    assert rules.nfz_clearance_m(out[0]).min() >= rules.margin_m
    assert out[0][1, 0] < 70.0 - rules.margin_m + 1e-6 and np.allclose(out[0][0], through[0])
    assert np.allclose(out[1], clear)


def test_strips_are_contiguous_and_about_equal_in_length() -> None:
    lanes = [np.array([[0.0, 10.0 * k], [100.0 + 20.0 * k, 10.0 * k]]) for k in range(9)]
    strips = split_strips(lanes, 3, 10.0)
    assert [lane for strip in strips for lane in strip] == lanes
    work = [sum(float(np.linalg.norm(b - a)) + 10.0 for a, b in s) for s in strips]
    assert max(work) - min(work) <= 100.0 + 20.0 * 8 + 10.0  # within one lane of each other


def test_the_hold_out_refuses_a_plan_no_better_than_its_seed_and_keeps_a_clearly_better_one(
    world: WorldModel,
) -> None:
    ctx = _ctx(world)
    rng = np.random.default_rng(4)
    box = [p.control_points_m for p in plan_parallel_track(ctx, 40.0, rng, "lkp").uav_paths]
    straight = [  # a 1 m hop at the staging point: it finds next to nothing
        np.linspace(np.append(u.start_enu_m, 40.0), np.append(u.end_enu_m + [0.0, 1.0], 40.0), 4)
        for u in ctx.world.scenario.uav_team.uavs
    ]
    assert not _holds_out(ctx, box, [cp.copy() for cp in box], rng)
    assert _holds_out(ctx, straight, box, rng)
    off = replace(ctx, params=replace(PARAMS, pos=replace(PARAMS.pos, holdout=False)))
    assert _holds_out(off, box, [cp.copy() for cp in box], rng)


def test_the_effort_rate_peaks_below_the_sweep_width() -> None:
    d = DetectionModel()
    h = 40.0
    assert d.effort_rate(h) == pytest.approx(2 * h * math.tan(math.radians(d.camera_fov_deg) / 2)
                                             * -math.log1p(-float(d.pass_probability(h))))  # fmt: skip
    assert d.effort_rate(40.0) > d.effort_rate(60.0)
    assert float(d.sweep_width_m(60.0)) > float(d.sweep_width_m(40.0))


def test_the_pos_planner_seeds_from_the_belief_track(world: WorldModel) -> None:
    from planner.pos_planner import candidate_seeds

    ctx = _ctx(world)
    particles = pos_particles(ctx, np.random.default_rng(1))
    labels = [label for label, _ in candidate_seeds(ctx, np.random.default_rng(1), None, particles)]
    assert labels[0].startswith("belief_track/") and any(lb.startswith("parallel_track/") for lb in labels)
