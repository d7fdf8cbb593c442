"""Gaussian-process posterior over the ground, conditioned on searcher and UAV pseudo-measurements.

Notation (planner-math section 5): ``F`` the fixed inputs (searcher tracks), ``U`` the UAV samples that
move every optimiser step, ``T`` the test cells. Once per plan:

    L_F = chol(K_FF + S_F),  A = L_F^-1 K_FT,  a = L_F^-1 y_F,  v_F = diag K_TT - 1^T (A o A),  mu_F = A^T a

Each step (exact Schur-complement update; ``C`` and ``S`` are the covariances of U with T and with
itself given F):

    B = L_F^-1 K_FU,  C = K_UT - B^T A,  S = K_UU + S_U - B^T B,  L_S = chol(S),  D = L_S^-1 C,
    r = L_S^-1 (y_U - B^T a),  v = v_F - 1^T (D o D),  mu = mu_F + D^T r

All functions work on a leading batch dimension (one entry per tile) with masks for padded points:
a padded training point has no covariance with anything and unit variance, so it changes nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from planner.kernels import gibbs_kernel_isotropic_2d

Tensor = torch.Tensor


@dataclass(frozen=True)
class Observations:
    """Training points: ``x (B, n, 2)`` metres, ``lengthscale (B, n)`` m, ``noise (B, n)`` variance,
    ``y (B, n)`` targets and ``mask (B, n)`` (1 for real points, 0 for padding)."""

    x: Tensor
    lengthscale: Tensor
    noise: Tensor
    y: Tensor
    mask: Tensor


@dataclass(frozen=True)
class QueryCells:
    """Where the posterior is wanted: ``x (B, t, 2)``, ``lengthscale (B, t)``."""

    x: Tensor
    lengthscale: Tensor


@dataclass(frozen=True)
class FixedConditioning:
    """The once-per-plan factors of the searcher data, per tile."""

    chol_f: Tensor  # (B, nf, nf)
    a_mat: Tensor  # (B, nf, t)   A = L_F^-1 K_FT
    a_vec: Tensor  # (B, nf, 1)   a = L_F^-1 y_F
    var_f: Tensor  # (B, t)
    mean_f: Tensor  # (B, t)
    fixed: Observations


def _masked_kernel(xa: Tensor, la: Tensor, ma: Tensor, xb: Tensor, lb: Tensor, mb: Tensor) -> Tensor:
    return gibbs_kernel_isotropic_2d(xa, la, xb, lb) * (ma.unsqueeze(-1) * mb.unsqueeze(-2))


def _train_covariance(obs: Observations) -> Tensor:
    """``K + diag(noise)`` with padded points decoupled (unit diagonal)."""
    k = _masked_kernel(obs.x, obs.lengthscale, obs.mask, obs.x, obs.lengthscale, obs.mask)
    diag = obs.noise * obs.mask + (1.0 - obs.mask)
    return k + torch.diag_embed(diag)


def condition_on_fixed(cells: QueryCells, fixed: Observations) -> FixedConditioning:
    """Factor the fixed (searcher) data once; prior variance of every cell is 1."""
    ones_t = torch.ones_like(cells.lengthscale)
    chol_f = torch.linalg.cholesky(_train_covariance(fixed))
    k_ft = _masked_kernel(fixed.x, fixed.lengthscale, fixed.mask, cells.x, cells.lengthscale, ones_t)
    a_mat = torch.linalg.solve_triangular(chol_f, k_ft, upper=False)
    a_vec = torch.linalg.solve_triangular(chol_f, (fixed.y * fixed.mask).unsqueeze(-1), upper=False)
    var_f = 1.0 - torch.sum(a_mat * a_mat, dim=-2)
    mean_f = (a_mat.transpose(-1, -2) @ a_vec).squeeze(-1)
    return FixedConditioning(chol_f, a_mat, a_vec, var_f, mean_f, fixed)


def update_with_moving(cond: FixedConditioning, cells: QueryCells, moving: Observations) -> tuple[Tensor, Tensor]:
    """Posterior ``(variance, mean)`` at the cells, ``(B, t)`` each, after adding the moving data."""
    f = cond.fixed
    ones_t = torch.ones_like(cells.lengthscale)
    k_fu = _masked_kernel(f.x, f.lengthscale, f.mask, moving.x, moving.lengthscale, moving.mask)
    b_mat = torch.linalg.solve_triangular(cond.chol_f, k_fu, upper=False)
    k_ut = _masked_kernel(moving.x, moving.lengthscale, moving.mask, cells.x, cells.lengthscale, ones_t)
    bt = b_mat.transpose(-1, -2)
    c_mat = k_ut - bt @ cond.a_mat
    s_mat = _train_covariance(moving) - bt @ b_mat
    chol_s = torch.linalg.cholesky(s_mat)
    d_mat = torch.linalg.solve_triangular(chol_s, c_mat, upper=False)
    resid = (moving.y * moving.mask).unsqueeze(-1) - bt @ cond.a_vec
    r_vec = torch.linalg.solve_triangular(chol_s, resid, upper=False)
    variance = cond.var_f - torch.sum(d_mat * d_mat, dim=-2)
    mean = cond.mean_f + (d_mat.transpose(-1, -2) @ r_vec).squeeze(-1)
    return variance, mean


def dense_posterior(cells: QueryCells, observations: Observations) -> tuple[Tensor, Tensor]:
    """Reference posterior by one joint Cholesky of all training points (for tests and small problems)."""
    ones_t = torch.ones_like(cells.lengthscale)
    chol = torch.linalg.cholesky(_train_covariance(observations))
    o = observations
    k_xt = _masked_kernel(o.x, o.lengthscale, o.mask, cells.x, cells.lengthscale, ones_t)
    w = torch.linalg.solve_triangular(chol, k_xt, upper=False)
    alpha = torch.linalg.solve_triangular(chol, (o.y * o.mask).unsqueeze(-1), upper=False)
    return 1.0 - torch.sum(w * w, dim=-2), (w.transpose(-1, -2) @ alpha).squeeze(-1)


def concat(a: Observations, b: Observations) -> Observations:
    """Both sets of training points in one (along the point axis)."""
    return Observations(
        torch.cat([a.x, b.x], dim=-2),
        torch.cat([a.lengthscale, b.lengthscale], dim=-1),
        torch.cat([a.noise, b.noise], dim=-1),
        torch.cat([a.y, b.y], dim=-1),
        torch.cat([a.mask, b.mask], dim=-1),
    )
