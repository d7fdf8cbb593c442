"""The Gibbs kernel and the structured GP posterior."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from planner.gp import Observations, QueryCells, concat, condition_on_fixed, dense_posterior, update_with_moving
from planner.ground_posterior import GroundPosterior, PointSet, TilingParams
from planner.kernels import gibbs_kernel, gibbs_kernel_isotropic_2d
from planner.params import SensorParams

F64 = torch.float64


def _varying_lengthscales(rng: np.random.Generator, n: int, dim: int) -> tuple[torch.Tensor, torch.Tensor]:
    x = torch.tensor(rng.uniform(0, 50, (n, dim)))
    # Strongly varying, non-smooth lengthscales: the case where a wrong prefactor loses PSD.
    ls = torch.tensor(rng.uniform(0.5, 30.0, (n, dim)))
    return x, ls


@pytest.mark.parametrize("dim", [2, 3])
def test_gibbs_kernel_is_psd_with_unit_diagonal(dim: int) -> None:
    rng = np.random.default_rng(dim)
    worst = math.inf
    for _ in range(30):
        x, ls = _varying_lengthscales(rng, 60, dim)
        k = gibbs_kernel(x, ls, x, ls)
        assert torch.allclose(torch.diagonal(k), torch.ones(60, dtype=F64))
        assert torch.allclose(k, k.T)
        worst = min(worst, float(torch.linalg.eigvalsh(k).min()))
    assert worst >= -1e-8


@pytest.mark.parametrize("dim", [2, 3])
def test_square_root_prefactor_on_isotropic_lengthscales_is_not_psd(dim: int) -> None:
    """The research code's defect, kept as a guard that the PSD test above can fail."""
    rng = np.random.default_rng(10 + dim)
    worst = math.inf
    for _ in range(30):
        x, ls = _varying_lengthscales(rng, 60, dim)
        iso = ls[:, :1].expand(-1, dim)
        s = iso[:, None, 0] ** 2 + iso[None, :, 0] ** 2
        wrong = torch.sqrt(2 * iso[:, None, 0] * iso[None, :, 0] / s) * torch.exp(-(torch.cdist(x, x) ** 2) / s)
        worst = min(worst, float(torch.linalg.eigvalsh(wrong).min()))
    assert worst < -1e-3


def test_gibbs_reduces_to_the_squared_exponential_for_a_constant_lengthscale() -> None:
    rng = np.random.default_rng(0)
    x = torch.tensor(rng.uniform(0, 40, (30, 3)))
    ls = torch.full((30, 3), 7.0, dtype=F64)
    se = torch.exp(-(torch.cdist(x, x) ** 2) / (2 * 7.0**2))
    assert torch.allclose(gibbs_kernel(x, ls, x, ls), se, atol=1e-12)


def test_isotropic_fast_kernel_matches_the_general_one() -> None:
    rng = np.random.default_rng(1)
    xa, xb = torch.tensor(rng.uniform(0, 2000, (40, 2))), torch.tensor(rng.uniform(0, 2000, (30, 2)))
    la, lb = torch.tensor(rng.uniform(5, 60, 40)), torch.tensor(rng.uniform(5, 60, 30))
    general = gibbs_kernel(xa, la[:, None].expand(-1, 2), xb, lb[:, None].expand(-1, 2))
    assert torch.allclose(gibbs_kernel_isotropic_2d(xa, la, xb, lb), general, atol=1e-10)


def test_footprint_lengthscale_grows_with_altitude_and_is_differentiable() -> None:
    sensor = SensorParams(footprint_floor_m=10.0, kappa=math.sqrt(2.0 / 3.0), camera_fov_deg=60.0)
    h = torch.tensor([0.0, 15.0, 30.0, 60.0], dtype=F64, requires_grad=True)
    ell = sensor.lengthscale_m(h)
    assert torch.allclose(
        ell.detach(), torch.tensor([10.0, 12.2, 17.3, 30.0], dtype=F64), atol=0.05
    )  # planner-math 3.2
    ell.sum().backward()
    assert h.grad is not None and bool(torch.all(h.grad[1:] > 0))
    noise = sensor.noise_variance(torch.tensor([0.0, 30.0, 120.0], dtype=F64))
    assert bool(torch.all(torch.diff(noise) > 0)) and float(noise[0]) == pytest.approx(sensor.noise_floor)


def _random_observations(rng: np.random.Generator, n: int, batch: int = 1) -> Observations:
    return Observations(
        torch.tensor(rng.uniform(0, 100, (batch, n, 2))),
        torch.tensor(rng.uniform(8, 30, (batch, n))),
        torch.tensor(rng.uniform(0.05, 0.8, (batch, n))),
        torch.tensor(rng.uniform(0, 1, (batch, n))),
        torch.ones(batch, n, dtype=F64),
    )


def _padded(obs: Observations, pad: int, rng: np.random.Generator) -> Observations:
    """The same observations plus ``pad`` masked points holding arbitrary values."""
    junk = _random_observations(rng, pad, batch=obs.x.shape[0])
    return concat(obs, Observations(junk.x * 10, junk.lengthscale, junk.noise, junk.y, torch.zeros_like(junk.mask)))


def test_structured_update_equals_the_dense_posterior() -> None:
    rng = np.random.default_rng(2)
    cells = QueryCells(torch.tensor(rng.uniform(0, 100, (1, 150, 2))), torch.full((1, 150), 10.0, dtype=F64))
    fixed, moving = _random_observations(rng, 120), _random_observations(rng, 40)
    var_s, mean_s = update_with_moving(condition_on_fixed(cells, fixed), cells, moving)
    var_d, mean_d = dense_posterior(cells, concat(fixed, moving))
    assert torch.allclose(var_s, var_d, atol=1e-8)
    assert torch.allclose(mean_s, mean_d, atol=1e-8)
    assert bool(torch.all(var_s > 0)) and bool(torch.all(var_s <= 1.0 + 1e-12))


def test_padded_points_change_nothing() -> None:
    rng = np.random.default_rng(3)
    cells = QueryCells(torch.tensor(rng.uniform(0, 100, (2, 50, 2))), torch.full((2, 50), 10.0, dtype=F64))
    fixed, moving = _random_observations(rng, 30, batch=2), _random_observations(rng, 10, batch=2)
    fixed_p, moving_p = _padded(fixed, 7, rng), _padded(moving, 5, rng)
    plain = update_with_moving(condition_on_fixed(cells, fixed), cells, moving)
    padded = update_with_moving(condition_on_fixed(cells, fixed_p), cells, moving_p)
    assert torch.allclose(plain[0], padded[0], atol=1e-12)
    assert torch.allclose(plain[1], padded[1], atol=1e-12)


def test_gradient_of_posterior_variance_reaches_uav_positions_and_altitudes() -> None:
    sensor = SensorParams()
    rng = np.random.default_rng(4)
    cells = QueryCells(torch.tensor(rng.uniform(0, 100, (1, 80, 2))), torch.full((1, 80), 10.0, dtype=F64))
    fixed = _random_observations(rng, 20)
    xy = torch.tensor(rng.uniform(20, 80, (1, 10, 2)), requires_grad=True)
    h = torch.full((1, 10), 40.0, dtype=F64, requires_grad=True)
    moving = Observations(
        xy,
        sensor.lengthscale_m(h),
        sensor.noise_variance(h),
        torch.zeros(1, 10, dtype=F64),
        torch.ones(1, 10, dtype=F64),
    )
    var, _ = update_with_moving(condition_on_fixed(cells, fixed), cells, moving)
    var.sum().backward()
    assert xy.grad is not None and h.grad is not None
    assert float(xy.grad.abs().sum()) > 0 and float(h.grad.abs().sum()) > 0


def _tiled_problem(rng: np.random.Generator):  # type: ignore[no-untyped-def]
    from planner.grid import GridSpec

    grid = GridSpec.from_extent(640.0, 640.0, 10.0)
    fixed = PointSet(rng.uniform(0, 640, (300, 2)), np.full(300, 13.0), np.full(300, 0.5), rng.uniform(0, 1, 300))
    return grid, fixed


def test_tiled_posterior_matches_the_single_exact_tile() -> None:
    from planner.ground_posterior import PointSet  # noqa: F401

    rng = np.random.default_rng(5)
    grid, fixed = _tiled_problem(rng)
    cells = np.arange(grid.n_cells)
    exact = GroundPosterior(grid, cells, 10.0, fixed, TilingParams(single_tile_max_cells=10**6))
    tiled = GroundPosterior(
        grid, cells, 10.0, fixed, TilingParams(single_tile_max_cells=100, tile_cells=256, halo_m=150)
    )
    assert tiled.layout.n_tiles == 16 and exact.layout.n_tiles == 1
    sensor = SensorParams()
    h = torch.tensor(rng.uniform(15, 120, 200), dtype=F64)
    xy = torch.tensor(rng.uniform(0, 640, (200, 2)), dtype=F64)
    args = (xy, sensor.lengthscale_m(h), sensor.noise_variance(h), torch.zeros(200, dtype=F64))
    v_exact, _ = exact.posterior(*args)
    v_tiled, _ = tiled.posterior(*args)
    assert float((exact.var_fixed - tiled.var_fixed).abs().max()) < 1e-3  # searchers truncated at 3 lengthscales
    assert float((v_exact - v_tiled).abs().max()) < 5e-3  # truncated covariance beyond the 150 m halo
    # Cells in the caller's order: the posterior of cell c is reported at position c.
    dense_v, _ = dense_posterior(
        QueryCells(torch.tensor(grid.cell_centres_enu_m())[None, :50], torch.full((1, 50), 10.0, dtype=F64)),
        concat(
            Observations(
                torch.tensor(fixed.xy)[None], torch.tensor(fixed.lengthscale)[None], torch.tensor(fixed.noise)[None],
                torch.tensor(fixed.y)[None], torch.ones(1, 300, dtype=F64),
            ),
            Observations(xy[None], args[1][None], args[2][None], args[3][None], torch.ones(1, 200, dtype=F64)),
        ),
    )  # fmt: skip
    assert torch.allclose(v_exact[:50], dense_v[0], atol=1e-8)


def _gp_sweep_width_m(sensor: SensorParams, alt_agl_m: float) -> float:
    """Variance removed per metre of a long straight pass at ``alt_agl_m`` (integrated across track)."""
    xs = torch.arange(-300.0, 301.0, sensor.sample_spacing_m, dtype=F64)
    h = torch.full((1, len(xs)), alt_agl_m, dtype=F64)
    uav = Observations(
        torch.stack([xs, torch.zeros_like(xs)], dim=1)[None], sensor.lengthscale_m(h), sensor.noise_variance(h),
        torch.zeros(1, len(xs), dtype=F64), torch.ones(1, len(xs), dtype=F64),
    )  # fmt: skip
    ys = torch.arange(-250.0, 251.0, 1.0, dtype=F64)
    cells = QueryCells(
        torch.stack([torch.zeros_like(ys), ys], dim=1)[None],
        torch.full((1, len(ys)), sensor.ground_lengthscale_m, dtype=F64),
    )
    variance, _ = dense_posterior(cells, uav)
    return float((1.0 - variance).sum())


def test_default_sensor_sweep_width_peaks_at_an_intermediate_altitude() -> None:
    """A camera covers most ground per metre at tens of metres (wider footprint, fading detection);
    the calibrated GP must agree, or the optimiser would hug the minimum altitude."""
    sensor = SensorParams()
    widths = {h: _gp_sweep_width_m(sensor, h) for h in (15.0, 30.0, 45.0, 60.0, 120.0)}
    best = max(widths, key=widths.__getitem__)
    assert best in (45.0, 60.0)
    assert widths[15.0] < 0.7 * widths[best] and widths[120.0] < 0.85 * widths[best]
    same_floor = SensorParams(footprint_floor_m=sensor.ground_lengthscale_m)  # the uncalibrated choice
    assert _gp_sweep_width_m(same_floor, 15.0) > _gp_sweep_width_m(same_floor, 60.0)
