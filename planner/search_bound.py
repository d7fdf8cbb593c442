"""An upper bound on what any plan could find: the optimal allocation of search effort (Koopman, Stone).

Under an exponential detection law a place given a hazard ``z`` (the sum of ``-ln(1 - p)`` over the passes
that reach it) finds a person there with ``1 - exp(-z)``. A metre of straight path at height ``h`` lays down
the hazard-area ``2 R(h) H(h)`` (``R = h tan(fov / 2)`` the footprint's half-width, ``H = -ln(1 - p(h))``), so
the team can spend at most the *effort* ``E = sum_uav budget_m 2 R(h*) H(h*)`` (hazard x m^2), ``h*`` the
height in the UAV band where ``2 R H`` peaks.

Binned into square cells of area ``A``, with ``D_j`` the weight of cell ``j`` that the searchers leave unfound
(``sum exp(-Lambda_i)`` over the people in it), the allocation maximising ``sum_j D_j (1 - exp(-z_j))`` subject
to ``sum_j z_j A = E`` and ``z_j >= 0`` is water-filling: ``z_j = max(0, ln(D_j / (mu A)))``, ``mu`` set by the
effort. It ignores transit, turns and path continuity, and treats the people as standing where they are at
one instant: an upper bound for its allocation belief, not a plan.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.errors import require

FloatArray = NDArray[np.float64]
DetectionCurve = Callable[[FloatArray], FloatArray]  # p(h): per-pass detection probability at h m AGL
_P_CEILING = 1.0 - 1e-12  # a certain detection keeps a finite hazard
_KEY_SHIFT = 1 << 32
_KEY_OFFSET = 1 << 31


@dataclass(frozen=True, slots=True)
class Bound:
    """What the optimal allocation finds: ``found_fraction`` of the judged people (searchers included), and
    ``covered_area_m2``, the area of the cells it gives any effort."""

    found_fraction: float
    covered_area_m2: float


def hazard_area_per_m(alt_agl_m: FloatArray, camera_fov_deg: float, detection: DetectionCurve) -> FloatArray:
    """``2 R(h) H(h)``: hazard x m^2 that one metre of straight path at ``alt_agl_m`` lays down."""
    h = np.asarray(alt_agl_m, dtype=np.float64)
    p = np.minimum(np.asarray(detection(h), dtype=np.float64), _P_CEILING)
    return np.asarray(2.0 * h * math.tan(math.radians(camera_fov_deg) / 2.0) * -np.log1p(-p))


def best_effort_altitude(
    alt_min_agl_m: float, alt_max_agl_m: float, camera_fov_deg: float, detection: DetectionCurve, step_m: float = 0.5
) -> float:
    """The height in ``[alt_min_agl_m, alt_max_agl_m]`` (searched every ``step_m``, both ends included) where
    a metre of path lays down the most hazard-area."""
    require(0 < alt_min_agl_m <= alt_max_agl_m, "alt_min_agl_m", "need 0 < alt_min_agl_m <= alt_max_agl_m")
    n = max(int(math.ceil((alt_max_agl_m - alt_min_agl_m) / step_m)), 1) + 1
    heights = np.linspace(alt_min_agl_m, alt_max_agl_m, n)
    return float(heights[int(np.argmax(hazard_area_per_m(heights, camera_fov_deg, detection)))])


def team_effort(
    path_lengths_m: Sequence[float], alt_agl_m: float, camera_fov_deg: float, detection: DetectionCurve
) -> float:
    """Hazard x m^2 the team can spend: its path lengths, all flown at ``alt_agl_m``."""
    per_m = float(hazard_area_per_m(np.asarray([alt_agl_m]), camera_fov_deg, detection)[0])
    return float(sum(path_lengths_m)) * per_m


def water_fill(cell_weights: FloatArray, cell_area_m2: float, effort: float) -> FloatArray:
    """Hazard per cell maximising ``sum_j w_j (1 - exp(-z_j))`` with ``sum_j z_j cell_area_m2 = effort``,
    ``z >= 0``: ``z_j = max(0, ln(w_j / (mu A)))``. Solved exactly: the ``k`` densest cells are searched, ``k``
    the largest for which raising them all to the ``k``-th one's level costs less than ``effort``."""
    w = np.asarray(cell_weights, dtype=np.float64)
    require(bool(np.all(w >= 0)), "cell_weights", "must be >= 0")
    require(cell_area_m2 > 0, "cell_area_m2", "must be > 0 m^2")
    require(effort >= 0, "effort", "must be >= 0")
    z = np.zeros(len(w))
    positive = np.flatnonzero(w > 0)
    if effort == 0 or len(positive) == 0:
        return z
    order = positive[np.argsort(-w[positive], kind="stable")]
    a = np.log(w[order] / cell_area_m2)  # ln density, decreasing
    k = np.arange(1, len(a) + 1)
    budget = effort / cell_area_m2
    active = int(np.count_nonzero(np.cumsum(a) - k * a < budget))  # a prefix: the cost grows with k
    level = (float(np.sum(a[:active])) - budget) / active  # ln mu
    z[order[:active]] = a[:active] - level
    return z


def allocation_bound(
    alloc_xy_m: FloatArray,
    alloc_weight: FloatArray,
    judged_xy_m: FloatArray,
    judged_hazard: FloatArray,
    effort: float,
    cell_m: float,
    extent_m: tuple[float, float, float, float] | None = None,
) -> Bound:
    """Water-fill ``effort`` over cells of side ``cell_m`` on the allocation belief (``(n, 2)`` points, their
    residual weights), then judge it on people at ``judged_xy_m`` whom the searchers have given
    ``judged_hazard``: ``mean_i (1 - exp(-Lambda_i - z_cell(i)))``. Outside ``extent_m`` (x_min, x_max,
    y_min, y_max) no effort can be spent (the allocation ignores points there; judged people there get none)."""
    require(cell_m > 0, "cell_m", "must be > 0 m")
    xy_a, xy_j = np.asarray(alloc_xy_m, dtype=np.float64), np.asarray(judged_xy_m, dtype=np.float64)
    weight = np.asarray(alloc_weight, dtype=np.float64)
    keep = _searchable(xy_a, extent_m) & (weight > 0)
    cells, inverse = np.unique(_cell_keys(xy_a[keep], cell_m), return_inverse=True)
    cell_weights = np.bincount(inverse, weights=weight[keep], minlength=len(cells)).astype(np.float64)
    z = water_fill(cell_weights, cell_m**2, effort)
    z_judged = np.where(_searchable(xy_j, extent_m), _lookup(cells, z, _cell_keys(xy_j, cell_m)), 0.0)
    hazard = np.asarray(judged_hazard, dtype=np.float64) + z_judged
    found = float(np.mean(-np.expm1(-hazard))) if len(hazard) else 0.0
    return Bound(found, float(np.count_nonzero(z > 0)) * cell_m**2)


def _searchable(xy: FloatArray, extent_m: tuple[float, float, float, float] | None) -> NDArray[np.bool_]:
    finite = np.all(np.isfinite(xy), axis=1)
    if extent_m is None:
        return finite
    x_min, x_max, y_min, y_max = extent_m
    x, y = xy[:, 0], xy[:, 1]
    return finite & (x >= x_min) & (x <= x_max) & (y >= y_min) & (y <= y_max)


def _cell_keys(xy: FloatArray, cell_m: float) -> NDArray[np.int64]:
    """One integer per cell (cells of side ``cell_m`` from the frame's origin; non-finite points get cell 0)."""
    ij = np.floor(np.nan_to_num(xy, nan=0.0, posinf=0.0, neginf=0.0) / cell_m).astype(np.int64)
    return np.asarray(ij[:, 0] * _KEY_SHIFT + (ij[:, 1] + _KEY_OFFSET), dtype=np.int64)


def _lookup(cells: NDArray[np.int64], values: FloatArray, keys: NDArray[np.int64]) -> FloatArray:
    """``values`` of the cells ``keys`` (``cells`` sorted), 0 for cells not among them."""
    if len(cells) == 0:
        return np.zeros(len(keys))
    at = np.minimum(np.searchsorted(cells, keys), len(cells) - 1)
    return np.where(cells[at] == keys, values[at], 0.0)
