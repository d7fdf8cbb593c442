"""Gibbs kernel and the camera footprint model (torch, float64, differentiable).

Textbook Gibbs kernel (Gibbs 1997; Rasmussen & Williams 2006, eq. 4.32), per-dimension prefactor:

.. math:: k(x, x') = \\prod_{d=1}^{D} \\sqrt{\\frac{2 \\ell_d(x) \\ell_d(x')}{\\ell_d(x)^2 + \\ell_d(x')^2}}
          \\exp\\Big(-\\sum_d \\frac{(x_d - x'_d)^2}{\\ell_d(x)^2 + \\ell_d(x')^2}\\Big)

It is positive semi-definite for any positive lengthscale functions, in any dimension, has ``k(x, x) = 1``
and reduces to the squared-exponential kernel ``exp(-|x - x'|^2 / (2 l^2))`` for a constant ``l``. With an
isotropic horizontal lengthscale the two horizontal prefactors multiply to ``2 l l' / (l^2 + l'^2)``
(power D/2 = 1 in 2-D); using power 1/2 there, as the research code did, is not PSD.

Footprint lengthscale (planner-math 3.2): a downward camera with full field of view ``fov`` at height
``h`` above ground has a footprint of half-width ``r = h tan(fov / 2)``; its observations get the
lengthscale ``l(h) = sqrt(l_floor^2 + (kappa h tan(fov / 2))^2)``, differentiable in ``h``.

Calibration. Ground cells carry their own lengthscale ``l0`` (the correlation length of the ground field),
distinct from the observation floor ``l_floor``. With ``l_floor = l0`` (planner-math's example) the Gibbs
prefactor ``2 l0 l / (l0^2 + l^2)`` blurs a high observation exactly as much as its footprint widens, and
the GP's sweep width (variance removed per metre flown) *falls* with altitude, while a camera's sweep
width ``2 r(h) p_detect(h)`` rises to a maximum at tens of metres before detection fades. Defaults
(``l0 = 20 m``, ``l_floor = 3 m``, ``kappa = 1``, ``sigma^2(h) = 0.2 + 1.0 (1 - exp(-0.01 h))``) put the GP's
sweep width maximum at 45-60 m and within about 20 % of a typical person-detection curve from 30 to
100 m (``tests/planner/test_gp.py`` checks the shape), so the optimiser's altitude choice is physical.
"""

from __future__ import annotations

import torch

Tensor = torch.Tensor


def gibbs_kernel(xa: Tensor, la: Tensor, xb: Tensor, lb: Tensor) -> Tensor:
    """General Gibbs kernel with a lengthscale per point and per dimension.

    xa: ``(..., n, D)`` points; la: ``(..., n, D)`` their lengthscales (> 0); xb, lb: ``(..., m, D)``.
    Returns ``(..., n, m)``.
    """
    la2 = la.unsqueeze(-2) ** 2
    lb2 = lb.unsqueeze(-3) ** 2
    s = la2 + lb2
    prefactor = torch.prod(torch.sqrt(2.0 * la.unsqueeze(-2) * lb.unsqueeze(-3) / s), dim=-1)
    diff2 = (xa.unsqueeze(-2) - xb.unsqueeze(-3)) ** 2
    return prefactor * torch.exp(-torch.sum(diff2 / s, dim=-1))


def gibbs_kernel_isotropic_2d(xa: Tensor, la: Tensor, xb: Tensor, lb: Tensor) -> Tensor:
    """The 2-D Gibbs kernel for isotropic lengthscales: ``2 l l' / (l^2 + l'^2) exp(-r^2 / (l^2 + l'^2))``.

    xa: ``(..., n, 2)``, la: ``(..., n)``; xb: ``(..., m, 2)``, lb: ``(..., m)``. Equal to
    :func:`gibbs_kernel` with both horizontal lengthscales set to ``l``; built from squared distances
    via a matrix product, which is much faster for large blocks.
    """
    s = la.unsqueeze(-1) ** 2 + lb.unsqueeze(-2) ** 2
    na = torch.sum(xa * xa, dim=-1, keepdim=True)
    nb = torch.sum(xb * xb, dim=-1).unsqueeze(-2)
    r2 = torch.clamp(na + nb - 2.0 * xa @ xb.transpose(-1, -2), min=0.0)
    return (2.0 * la.unsqueeze(-1) * lb.unsqueeze(-2) / s) * torch.exp(-r2 / s)
