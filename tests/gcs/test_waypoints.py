"""Waypoint selection: the legs flown stay within tolerance of the Bezier curve and clear of the DEM.

The property test checks the produced items with its own geometry (KD-tree over a 5 cm sampling of the
Bezier curve; DEM sampled every eighth of a cell), not with the converter's helpers.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from gcs.errors import MissionError
from gcs.geo.geodetic import e7_to_deg
from gcs.mission.convert import convert_path
from gcs.mission.items import MavCmd, MavFrame
from gcs.mission.waypoints import LegLimits, first_violation, fixed_spacing_waypoints, reference_curve
from planner import bezier
from planner.grid import GridSpec
from planner.plan import UavPath
from planner.scenario import NoFlyZone
from planner.terrain import Terrain
from tests.gcs import mission_helpers as mh


def _flown_legs(cm, site, terrain: Terrain, home_ground: float) -> tuple[np.ndarray, np.ndarray]:
    """``(k, 2)`` positions and ``(k,)`` AMSL heights of take-off point and waypoints, decoded from the items."""
    nav = [it for it in cm.vehicle_mission.mission if it.command in (MavCmd.NAV_TAKEOFF, MavCmd.NAV_WAYPOINT)]
    if cm.autopilot == "ardupilot":
        nav = [it for it in nav if it.seq != 0]
    pos = site.frame.to_enu_m(e7_to_deg([it.y for it in nav]), e7_to_deg([it.x for it in nav]))
    z = np.array([it.z for it in nav])
    frames = {it.frame for it in nav[1:]}
    if frames == {MavFrame.GLOBAL_INT}:
        return pos, z  # synthetic datum: vehicle AMSL == DEM heights
    if frames == {MavFrame.GLOBAL_RELATIVE_ALT_INT}:
        return pos, z + home_ground
    assert frames == {MavFrame.GLOBAL_TERRAIN_ALT_INT}
    return pos, z  # AGL (take-off is relative to home = AGL there)


def _dense_legs(pos: np.ndarray, alt: np.ndarray, step_m: float) -> tuple[np.ndarray, np.ndarray]:
    out_p, out_a = [pos[:1]], [alt[:1]]
    for a, b, za, zb in zip(pos[:-1], pos[1:], alt[:-1], alt[1:], strict=True):
        m = max(int(np.ceil(np.linalg.norm(b - a) / step_m)), 1)
        s = np.linspace(0, 1, m + 1)[1:]
        out_p.append(a + s[:, None] * (b - a))
        out_a.append(za + s * (zb - za))
    return np.vstack(out_p), np.concatenate(out_a)


def _curve_to_polyline_distance(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    a, b = poly[:-1], poly[1:]
    ab = b - a
    best = np.full(len(points), np.inf)
    for chunk in np.array_split(np.arange(len(points)), max(len(points) // 2000, 1)):
        p = points[chunk][:, None, :]
        t = np.clip(np.sum((p - a) * ab, axis=2) / np.maximum(np.sum(ab * ab, axis=1), 1e-12), 0, 1)
        d = np.linalg.norm(p - (a + t[..., None] * ab), axis=2).min(axis=1)
        best[chunk] = d
    return best


CASES = [(seed, ap, frame) for seed in range(4) for ap, frame in (("px4", "amsl"), ("ardupilot", "rel_home"))]
CASES += [(10, "ardupilot", "terrain"), (11, "px4", "rel_home")]


@pytest.mark.parametrize("seed, autopilot, alt_frame", CASES)
def test_legs_stay_within_tolerance_of_the_bezier_and_above_clearance(seed: int, autopilot: str, alt_frame: str):
    rng = np.random.default_rng(seed)
    terrain = mh.terrain(seed, size_m=1200.0, resolution_m=float(rng.choice([5.0, 10.0, 20.0])), relief_m=90.0)
    path = mh.curvy_path(rng, 1200.0, n=30)
    site = mh.site(terrain)
    params = mh.mission_params(
        lateral_tolerance_m=2.0, min_clearance_m=15.0, alt_frame=alt_frame, rtl_alt_rel_home_m=200
    )
    cm = convert_path("uav1", path.sample(1.0), site, params, autopilot, 8.0)

    home_ground = float(terrain.elevation_at(path.control_points_m[:1, :2])[0])
    pos, alt = _flown_legs(cm, site, terrain, home_ground)
    curve = bezier.evaluate(
        path.control_points_m, np.linspace(0, bezier.n_segments(path.control_points_m), 20000)
    )  # the true curve
    assert np.max(np.linalg.norm(np.diff(curve[:, :2], axis=0), axis=1)) < 0.1
    leg_p, leg_alt = _dense_legs(pos, alt, terrain.grid.resolution_m / 8)

    # Lateral: every point of every leg near the curve, and every curve point near some leg.
    d_leg, _ = cKDTree(curve[:, :2]).query(leg_p)
    assert d_leg.max() <= 2.0 + 0.05
    assert _curve_to_polyline_distance(curve[:, :2], pos).max() <= 2.0 + 1e-6
    # Vertical: clearance over the DEM between waypoints, and the ceiling.
    ground = terrain.elevation_at(leg_p)
    agl = leg_alt if alt_frame == "terrain" else leg_alt - ground
    assert agl.min() >= 15.0 - 1e-6
    assert agl.max() <= 120.0 + 1e-6
    # Fewer items than the plan.geojson's 5 m vertices, and far fewer than 1 per 5 m.
    assert cm.report.waypoints < 0.5 * cm.curve.total_length_m / 5.0
    assert cm.report.min_clearance_m >= 15.0 and cm.report.max_lateral_error_m <= 2.0


def test_greedy_needs_fewer_waypoints_than_fixed_spacing_that_passes():
    terrain = mh.terrain(5, relief_m=60.0)
    path = mh.curvy_path(np.random.default_rng(5), 1200.0, n=40)
    limits = LegLimits(2.0, 3.0, 10.0, 120.0)
    cm = convert_path("uav1", path.sample(1.0), mh.site(terrain), mh.mission_params(rtl_alt_rel_home_m=200), "px4", 8.0)
    curve = reference_curve(path.sample(1.0), terrain, limits, "uav1")
    passing = [s for s in (2.0, 4.0, 6.0, 8.0, 12.0, 16.0, 24.0, 32.0)
               if first_violation(curve, fixed_spacing_waypoints(curve, s), terrain, limits) is None]  # fmt: skip
    assert passing, "some fixed spacing must pass"
    best_fixed = len(fixed_spacing_waypoints(curve, max(passing)))
    assert cm.report.waypoints < 0.8 * best_fixed
    assert first_violation(curve, fixed_spacing_waypoints(curve, 64.0), terrain, limits) is not None


def _ridge_terrain(height_m: float) -> Terrain:
    """Flat at 100 m with a one-cell ridge along x = 105 m (a cell centre), 10 m cells."""
    grid = GridSpec.from_extent(300.0, 200.0, 10.0)
    z = np.full(grid.shape, 100.0)
    z[:, 10] += height_m
    return Terrain(grid, z, "synthetic")


def _straight(agl: float) -> np.ndarray:
    x = np.linspace(50.0, 250.0, 101)
    return np.column_stack([x, np.full_like(x, 55.0), np.full_like(x, agl)])


def test_terrain_rising_between_samples_raises_the_legs_qgc_style():
    # Samples every 2 m straddle the ridge crest at x = 104 and 106: the chord between them dips 2 m below
    # the crest. The planned height is just above the clearance, so the converter must lift that chord.
    terrain = _ridge_terrain(20.0)
    params = mh.mission_params(min_clearance_m=10.0, rtl_alt_rel_home_m=50.0)
    cm = convert_path("uav1", _straight(10.1), mh.site(terrain), params, "px4", 8.0)
    assert cm.curve.lift_m.max() > 1.0
    assert cm.report.max_height_adjustment_m == pytest.approx(cm.curve.lift_m.max())
    assert cm.report.min_clearance_m >= 10.0
    z = [it.z for it in cm.vehicle_mission.mission if it.command == MavCmd.NAV_WAYPOINT]
    assert max(z) > 100.0 + 20.0 + 10.0  # a waypoint raised above the crest clearance


def test_terrain_too_steep_for_the_vertical_tolerance_is_an_error_naming_the_vehicle():
    with pytest.raises(MissionError, match=r"uav 'uav7'.*terrain rises"):
        convert_path("uav7", _straight(10.1), mh.site(_ridge_terrain(200.0)), mh.mission_params(), "px4", 8.0)


def test_legs_never_cut_into_a_no_fly_circle_the_curve_skirts():
    terrain = mh.terrain(2, relief_m=20.0)
    centre, radius = np.array([600.0, 600.0]), 100.0
    a = np.linspace(np.pi, 0.0, 200)
    arc = centre + (radius + 1.0) * np.column_stack([np.cos(a), np.sin(a)])  # 1 m outside, tolerance 2 m
    polyline = np.column_stack([arc, np.full(len(arc), 40.0)])
    site = mh.site(terrain, (NoFlyZone("hospital", centre, radius),))
    cm = convert_path("uav1", polyline, site, mh.mission_params(rtl_alt_rel_home_m=100.0), "px4", 8.0)
    nav = [it for it in cm.vehicle_mission.mission if it.command in (MavCmd.NAV_TAKEOFF, MavCmd.NAV_WAYPOINT)]
    pos = site.frame.to_enu_m(e7_to_deg([it.y for it in nav]), e7_to_deg([it.x for it in nav]))
    dense, _ = _dense_legs(pos, np.zeros(len(pos)), 0.05)
    assert np.linalg.norm(dense - centre, axis=1).min() > radius
    circles = [it for it in cm.vehicle_mission.fence if it.command == MavCmd.NAV_FENCE_CIRCLE_EXCLUSION]
    assert [c.param1 for c in circles] == [radius]


@pytest.mark.parametrize(
    "mutate, match",
    [
        (lambda p: p.__setitem__((5, 0), np.nan), "NaN"),
        (lambda p: p.__setitem__((slice(None), 0), p[:, 0] + 1000.0), "leaves the DEM"),
        (lambda p: p.__setitem__((slice(None), 2), 5.0), "below the minimum clearance"),
        (lambda p: p.__setitem__((slice(None), 2), 500.0), "above the maximum"),
    ],
)
def test_bad_paths_are_errors_naming_the_vehicle_and_cause(mutate, match):
    terrain = mh.terrain(1)
    polyline = UavPath(
        "x", bezier.polyline_to_chain(np.array([[300.0, 300, 40], [600, 500, 40], [900, 400, 40]])), 8
    ).sample(1.0)
    polyline = polyline.copy()
    mutate(polyline)
    with pytest.raises(MissionError, match=rf"uav 'uav3'.*{match}"):
        convert_path("uav3", polyline, mh.site(terrain), mh.mission_params(), "px4", 8.0)


def test_path_into_a_no_fly_zone_is_an_error():
    site = mh.site(mh.terrain(1), (NoFlyZone("z", np.array([600.0, 450.0]), 30.0),))
    polyline = np.array([[300.0, 450.0, 40.0], [900.0, 450.0, 40.0]])
    with pytest.raises(MissionError, match=r"uav 'uav1'.*no-fly"):
        convert_path("uav1", polyline, site, mh.mission_params(), "px4", 8.0)


@pytest.mark.parametrize("agl", [15.0, 120.0])
def test_a_path_planned_exactly_at_a_limit_converts_and_keeps_it(agl):
    # The planner may fly exactly at uav.alt_min_agl_m / alt_max_agl_m; the mission must still keep them.
    terrain = mh.terrain(6, relief_m=40.0)
    xy = mh.curvy_points(np.random.default_rng(6), 1200.0, n=20)
    path = UavPath("uav1", bezier.polyline_to_chain(np.column_stack([xy, np.full(len(xy), agl)])), 8.0)
    params = mh.mission_params(min_clearance_m=15.0, max_alt_agl_m=120.0, rtl_alt_rel_home_m=150.0)
    cm = convert_path("uav1", path.sample(1.0), mh.site(terrain), params, "px4", 8.0)
    assert 15.0 <= cm.report.min_clearance_m and cm.report.max_alt_agl_m <= 120.0
    assert cm.report.max_vertical_error_m <= 3.0 + 0.1
