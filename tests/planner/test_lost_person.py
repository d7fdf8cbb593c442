"""Properties of the lost-person Monte Carlo models and their heatmaps."""

from __future__ import annotations

import numpy as np
import pytest

from planner.errors import InvalidScenarioError
from planner.grid import GridSpec
from planner.lost_person import (
    DynamicWalkerModel,
    DynamicWalkerParams,
    RingDistanceModel,
    RingDistanceParams,
    heatmap_from_positions,
    heatmap_over_window,
    snapshot_times_s,
)
from planner.lost_person.ring import RING_PROBABILITIES
from planner.terrain import Terrain
from tests.conftest import plane_terrain

# ISRID distance rings (Koester, Lost Person Behavior, 2008), hiker in temperate mountainous terrain, as
# transcribed by IGT4SAR (dferguso/IGT4SAR IPP_EuclideanDistance2.py), km at 25/50/75/95 %. Cited
# reference values for validation only; the product ships no ISRID data.
ISRID_HIKER_TM_KM = (1.13, 3.06, 5.79, 18.19)


def test_heatmap_sums_to_one_and_accounts_for_the_mass_outside(small_terrain: Terrain) -> None:
    model = DynamicWalkerModel()
    tracks = model.simulate(
        small_terrain, np.array([200.0, 200.0]), 4000, snapshot_times_s(1800, 300), np.random.default_rng(1)
    )
    positions = tracks.positions_at(1800.0)
    outside = ~small_terrain.grid.contains(positions)
    assert 0 < outside.sum() < len(positions)  # the case worth testing: some walkers did leave
    for sigma in (0.0, 1.5):
        hm = heatmap_from_positions(small_terrain.grid, positions, smooth_sigma_cells=sigma)
        assert hm.probability.sum() == pytest.approx(1.0, abs=1e-12)
        assert np.all(hm.probability >= 0)
        assert hm.outside_mass == pytest.approx(outside.mean())
        assert hm.absolute().sum() == pytest.approx(1.0 - outside.mean())


def test_histogram_counts_each_walker_in_its_cell() -> None:
    grid = GridSpec.from_extent(30.0, 20.0, 10.0)
    pts = np.array([[5.0, 5.0], [5.0, 6.0], [25.0, 15.0], [100.0, 0.0]])
    hm = heatmap_from_positions(grid, pts)
    expected = np.zeros(grid.shape)
    expected[0, 0], expected[1, 2] = 2 / 3, 1 / 3
    assert np.allclose(hm.probability, expected)
    assert hm.outside_mass == pytest.approx(0.25)


def test_a_weighted_histogram_counts_each_walker_by_its_weight() -> None:
    grid = GridSpec.from_extent(30.0, 20.0, 10.0)
    pts = np.array([[5.0, 5.0], [5.0, 6.0], [25.0, 15.0], [100.0, 0.0]])
    hm = heatmap_from_positions(grid, pts, weights=np.array([0.0, 1.0, 3.0, 4.0]))
    expected = np.zeros(grid.shape)
    expected[0, 0], expected[1, 2] = 1 / 4, 3 / 4  # a walker of weight 0 counts for nothing
    assert np.allclose(hm.probability, expected)
    assert hm.outside_mass == pytest.approx(0.5)  # the weight outside over the whole weight
    with pytest.raises(InvalidScenarioError, match="weights"):
        heatmap_from_positions(grid, pts, weights=np.ones(3))


@pytest.mark.parametrize("make_model", [lambda: DynamicWalkerModel(), lambda: RingDistanceModel(_ring_params())])
def test_same_seed_same_heatmap_different_seed_different(small_terrain: Terrain, make_model) -> None:  # type: ignore[no-untyped-def]
    model = make_model()
    times = snapshot_times_s(900, 300)

    def heat(seed: int) -> np.ndarray:
        t = model.simulate(small_terrain, np.array([200.0, 200.0]), 3000, times, np.random.default_rng(seed))
        return heatmap_from_positions(small_terrain.grid, t.positions_at(900.0)).probability

    assert np.array_equal(heat(5), heat(5))
    assert not np.allclose(heat(5), heat(6))


@pytest.mark.parametrize("alpha, direction", [(-5.0, -1.0), (5.0, 1.0)])
def test_dynamic_walkers_drift_downhill_for_negative_alpha(alpha: float, direction: float) -> None:
    grid = GridSpec.from_extent(2000.0, 2000.0, 10.0)
    terrain = plane_terrain(grid, 0.1, 0.0)  # rises to the east
    model = DynamicWalkerModel(DynamicWalkerParams(alpha=alpha))
    lkp = np.array([1000.0, 1000.0])
    tracks = model.simulate(terrain, lkp, 2000, snapshot_times_s(300, 300), np.random.default_rng(2))
    disp = tracks.positions_at(300.0) - lkp
    # Documented sign: F^G = grad(g) points uphill; alpha < 0 pushes walkers downhill (west here).
    assert direction * disp[:, 0].mean() > 10.0 * disp[:, 0].std() / np.sqrt(len(disp))
    assert abs(disp[:, 1].mean()) < 4.0 * disp[:, 1].std() / np.sqrt(len(disp))
    expected_x = 0.5 * alpha * 0.1 / 70.0 * 300.0**2  # constant force: x = F t^2 / (2 m)
    assert disp[:, 0].mean() == pytest.approx(expected_x, rel=0.1)


def test_random_force_has_no_directional_bias_on_flat_ground() -> None:
    grid = GridSpec.from_extent(2000.0, 2000.0, 10.0)
    terrain = plane_terrain(grid, 0.0, 0.0)
    lkp = np.array([1000.0, 1000.0])
    tracks = DynamicWalkerModel().simulate(terrain, lkp, 20000, snapshot_times_s(1200, 600), np.random.default_rng(3))
    disp = tracks.positions_at(1200.0) - lkp
    spread = disp.std(axis=0)
    assert np.all(spread > 20.0)  # the noise really moves people
    assert np.all(np.abs(disp.mean(axis=0)) < 4.0 * spread / np.sqrt(len(disp)))
    assert spread[0] == pytest.approx(spread[1], rel=0.05)  # isotropic
    # A genuinely random force: headings of the displacements are uniform, not one fixed direction.
    headings = np.arctan2(disp[:, 1], disp[:, 0])
    counts, _ = np.histogram(headings, bins=8, range=(-np.pi, np.pi))
    assert counts.min() > 0.9 * len(disp) / 8


def test_white_noise_effect_does_not_depend_on_the_time_step() -> None:
    grid = GridSpec.from_extent(2000.0, 2000.0, 10.0)
    terrain = plane_terrain(grid, 0.0, 0.0)
    lkp = np.array([1000.0, 1000.0])
    spreads = []
    for dt in (1.0, 4.0):
        model = DynamicWalkerModel(DynamicWalkerParams(time_step_s=dt))
        t = model.simulate(terrain, lkp, 10000, snapshot_times_s(1200, 600), np.random.default_rng(4))
        spreads.append(float(np.std(t.positions_at(1200.0) - lkp)))
    assert spreads[0] == pytest.approx(spreads[1], rel=0.1)


def test_ring_model_reproduces_its_own_rings_on_a_wide_domain() -> None:
    grid = GridSpec.from_extent(40_000.0, 40_000.0, 200.0)
    terrain = plane_terrain(grid, 0.0, 0.0)
    params = RingDistanceParams(ISRID_HIKER_TM_KM)
    lkp = np.array([20_000.0, 20_000.0])
    end_s = 1e7  # long after everyone stopped
    tracks = RingDistanceModel(params).simulate(terrain, lkp, 20000, np.array([0.0, end_s]), np.random.default_rng(5))
    distance_km = np.linalg.norm(tracks.positions_at(end_s) - lkp, axis=1) / 1000.0
    quantiles = np.quantile(distance_km, RING_PROBABILITIES)
    # Stated tolerance: each ring within 5 % (Monte Carlo error with 20,000 walkers is about 2 %).
    assert np.allclose(quantiles, ISRID_HIKER_TM_KM, rtol=0.05)
    assert np.allclose(tracks.positions_at(0.0), lkp)


def test_ring_walkers_move_during_the_search_and_never_exceed_the_speed_limit() -> None:
    grid = GridSpec.from_extent(10_000.0, 10_000.0, 100.0)
    terrain = plane_terrain(grid, 0.0, 0.0)
    params = RingDistanceParams((0.3, 0.8, 1.5, 3.5), max_speed_m_s=1.2)
    lkp = np.array([5000.0, 5000.0])
    times = snapshot_times_s(7200.0, 60.0)
    tracks = RingDistanceModel(params).simulate(terrain, lkp, 3000, times, np.random.default_rng(6))
    step_m = np.linalg.norm(np.diff(tracks.positions_enu_m.astype(np.float64), axis=0), axis=2)
    assert step_m.max() <= 1.2 * 60.0 * 1.0001
    moving_at_end = step_m[-1] > 0
    assert 0.1 < moving_at_end.mean() < 0.95  # some still walking after 2 h, some have stopped


def test_ring_model_downhill_bias_sends_more_walkers_downhill() -> None:
    grid = GridSpec.from_extent(4000.0, 4000.0, 20.0)
    terrain = plane_terrain(grid, 0.05, 0.0)
    lkp = np.array([2000.0, 2000.0])
    shares = []
    for bias in (0.0, 1.0):
        model = RingDistanceModel(RingDistanceParams((0.3, 0.8, 1.5, 3.5), downhill_bias=bias))
        t = model.simulate(terrain, lkp, 8000, np.array([0.0, 1e7]), np.random.default_rng(7))
        shares.append(float(np.mean(t.positions_at(1e7)[:, 0] < lkp[0])))
    assert shares[0] == pytest.approx(0.5, abs=0.03)
    assert shares[1] > shares[0] + 0.1


def test_window_heatmap_pools_snapshots(small_terrain: Terrain) -> None:
    model = RingDistanceModel(_ring_params())
    tracks = model.simulate(
        small_terrain, np.array([200.0, 200.0]), 2000, snapshot_times_s(1800, 300), np.random.default_rng(1)
    )
    hm = heatmap_over_window(small_terrain.grid, tracks, 600.0, 1800.0)
    pooled = tracks.positions_enu_m[2:].reshape(-1, 2)
    assert hm.outside_mass == pytest.approx(np.mean(~small_terrain.grid.contains(pooled)))
    assert hm.probability.sum() == pytest.approx(1.0)


def _ring_params() -> RingDistanceParams:
    return RingDistanceParams((0.1, 0.2, 0.35, 0.7), mobile_time_scale_s=1800.0)


def test_numpy_gaussian_smoothing_matches_scipy() -> None:
    from scipy.ndimage import gaussian_filter

    from planner.smoothing import gaussian_smooth

    grid = np.random.default_rng(0).random((37, 50))
    for sigma in (0.6, 1.5, 4.0):
        assert np.allclose(gaussian_smooth(grid, sigma), gaussian_filter(grid, sigma, mode="constant"), atol=1e-12)
