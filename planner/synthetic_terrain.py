"""Seeded synthetic terrain: fractional-Brownian spectral synthesis.

A white-noise field is shaped in the Fourier domain with an amplitude spectrum ``|k|^(-beta/2)``
(power spectrum ``|k|^-beta``; natural terrain has ``beta`` of about 3 to 4), high-passed below
``1 / feature_size_m`` so the largest hills have a controlled size, synthesised on a grid twice as large
and cropped (so the periodic FFT leaves no seam), then scaled to the requested relief.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.errors import require
from planner.grid import GridSpec
from planner.terrain import Terrain


@dataclass(frozen=True, slots=True)
class SyntheticTerrainParams:
    """Shape of the synthetic landscape.

    base_elevation_amsl_m: mean height, metres AMSL.
    relief_m: peak-to-peak height range over the grid, metres.
    spectral_exponent: ``beta`` of the power spectrum ``|k|^-beta``; larger is smoother.
    feature_size_m: wavelength above which the spectrum is flattened (largest hill size), metres.
    """

    base_elevation_amsl_m: float = 500.0
    relief_m: float = 60.0
    spectral_exponent: float = 3.4
    feature_size_m: float = 600.0

    def __post_init__(self) -> None:
        require(self.relief_m >= 0, "terrain.relief_m", f"must be >= 0 m, got {self.relief_m} m")
        require(
            1.0 <= self.spectral_exponent <= 6.0,
            "terrain.spectral_exponent",
            f"must lie in [1, 6] (dimensionless), got {self.spectral_exponent}",
        )
        require(self.feature_size_m > 0, "terrain.feature_size_m", f"must be > 0 m, got {self.feature_size_m} m")


def generate_terrain(grid: GridSpec, params: SyntheticTerrainParams, rng: np.random.Generator) -> Terrain:
    """Generate a :class:`Terrain` on ``grid`` from ``rng`` (same seed, same landscape)."""
    field = _fbm_field(2 * grid.n_y, 2 * grid.n_x, grid.resolution_m, params, rng)
    oy, ox = grid.n_y // 2, grid.n_x // 2
    crop = field[oy : oy + grid.n_y, ox : ox + grid.n_x]
    span = float(crop.max() - crop.min())
    scaled = (crop - crop.mean()) * (params.relief_m / span if span > 0 else 0.0)
    return Terrain(grid, params.base_elevation_amsl_m + scaled, vertical_datum="synthetic")


def _fbm_field(
    n_y: int, n_x: int, resolution_m: float, params: SyntheticTerrainParams, rng: np.random.Generator
) -> NDArray[np.float64]:
    noise = rng.standard_normal((n_y, n_x))
    ky = np.fft.fftfreq(n_y, d=resolution_m)
    kx = np.fft.rfftfreq(n_x, d=resolution_m)
    k = np.hypot(ky[:, None], kx[None, :])
    k_min = 1.0 / params.feature_size_m
    amplitude = np.maximum(k, k_min) ** (-params.spectral_exponent / 2.0)
    amplitude[0, 0] = 0.0
    spectrum = np.fft.rfft2(noise) * amplitude
    return np.fft.irfft2(spectrum, s=(n_y, n_x))
