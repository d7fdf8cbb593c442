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

import math
from dataclasses import dataclass

import torch

from planner.errors import require

Tensor = torch.Tensor


@dataclass(frozen=True, slots=True)
class SensorParams:
    """The GP measurement model.

    ground_lengthscale_m: ``l0``, correlation length of the ground field (lengthscale of the cells).
    footprint_floor_m: ``l_floor``, lengthscale of an observation from (almost) ground level.
    kappa: footprint-to-lengthscale factor.
    camera_fov_deg: full field of view of the downward camera.
    noise_floor: ``sigma_0^2``, noise variance of an observation at ground level.
    noise_gain, noise_rate_per_m: ``A`` and ``B`` of ``sigma^2(h) = sigma_0^2 + A (1 - exp(-B h))``.
    sample_spacing_m: path length one UAV sample stands for; a sample covering ``ds`` metres has its noise
        scaled by ``sample_spacing_m / ds`` so information is proportional to path length flown.
    searcher_footprint_m: effective half-width of what a searcher sees (sets its lengthscale).
    searcher_noise: noise variance of a searcher pseudo-measurement per ``sample_spacing_m``.
    """

    ground_lengthscale_m: float = 20.0
    footprint_floor_m: float = 3.0
    kappa: float = 1.0
    camera_fov_deg: float = 60.0
    noise_floor: float = 0.2
    noise_gain: float = 1.0
    noise_rate_per_m: float = 0.01
    sample_spacing_m: float = 10.0
    searcher_footprint_m: float = 10.0
    searcher_noise: float = 1.0

    def __post_init__(self) -> None:
        require(self.ground_lengthscale_m > 0, "planner.sensor.ground_lengthscale_m", "must be > 0 m")
        require(self.footprint_floor_m > 0, "planner.sensor.footprint_floor_m", "must be > 0 m")
        require(self.kappa > 0, "planner.sensor.kappa", "must be > 0")
        require(0 < self.camera_fov_deg < 170, "planner.sensor.camera_fov_deg", "must be in (0, 170) deg")
        require(self.noise_floor > 0, "planner.sensor.noise_floor", "must be > 0 (keeps S well conditioned)")
        require(self.noise_gain >= 0, "planner.sensor.noise_gain", "must be >= 0")
        require(self.noise_rate_per_m >= 0, "planner.sensor.noise_rate_per_m", "must be >= 0 per m")
        require(self.sample_spacing_m > 0, "planner.sensor.sample_spacing_m", "must be > 0 m")
        require(self.searcher_noise > 0, "planner.sensor.searcher_noise", "must be > 0")

    def lengthscale_m(self, alt_agl_m: Tensor) -> Tensor:
        """Horizontal lengthscale of an observation from ``alt_agl_m`` (differentiable in altitude)."""
        half_tan = math.tan(math.radians(self.camera_fov_deg) / 2.0)
        return torch.sqrt(self.footprint_floor_m**2 + (self.kappa * half_tan * alt_agl_m) ** 2)

    def noise_variance(self, alt_agl_m: Tensor) -> Tensor:
        """``sigma^2(h) = sigma_0^2 + A (1 - exp(-B h))``."""
        return self.noise_floor + self.noise_gain * (1.0 - torch.exp(-self.noise_rate_per_m * alt_agl_m))

    def searcher_lengthscale_m(self) -> float:
        return math.sqrt(self.footprint_floor_m**2 + (self.kappa * self.searcher_footprint_m) ** 2)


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
