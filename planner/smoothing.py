"""Separable Gaussian smoothing of grids with zero padding (numpy only; scipy.ndimage costs a second to import)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def gaussian_kernel(sigma_cells: float, truncate: float = 4.0) -> FloatArray:
    """Normalised 1-D Gaussian taps out to ``truncate`` standard deviations."""
    radius = max(1, int(truncate * sigma_cells + 0.5))
    x = np.arange(-radius, radius + 1, dtype=np.float64)
    k = np.exp(-0.5 * (x / sigma_cells) ** 2)
    return np.asarray(k / k.sum())


def gaussian_smooth(values: FloatArray, sigma_cells: float) -> FloatArray:
    """Gaussian blur of a 2-D array; outside the array counts as zero (mass may leave at the edges)."""
    if sigma_cells <= 0:
        return np.asarray(values, dtype=np.float64)
    k = gaussian_kernel(sigma_cells)
    r = len(k) // 2
    out = np.asarray(values, dtype=np.float64)
    for axis in (0, 1):
        padded = np.pad(out, [(r, r) if a == axis else (0, 0) for a in (0, 1)])
        windows = np.lib.stride_tricks.sliding_window_view(padded, len(k), axis=axis)
        out = windows @ k
    return out
