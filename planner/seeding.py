"""Informative initial routes for the team (the optimiser is local, so where it starts matters).

1. Value of looking at a cell: ``w_c = p_c * var_F(c)``, the lost-person probability times what the
   searchers leave unexplained (their posterior variance), smoothed over a camera footprint.
2. Sites: greedy maxima of ``w`` at least ``site_spacing_m`` apart, inside the area and clear of no-fly zones.
3. Routes: a team orienteering heuristic. Sites are inserted, one at a time, into the route (of any UAV)
   where they add the most value per metre of extra length, as long as every route fits its budget
   (times ``budget_fill``); 2-opt shortens each route between insertion rounds.
The result is one ``(k, 3)`` waypoint polyline per UAV at ``alt_agl_m``, before no-fly detours.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.grid import GridSpec
from planner.safety import FlightRules
from planner.smoothing import gaussian_smooth

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class SeedParams:
    """alt_agl_m: altitude of the initial routes; site_spacing_m: distance between sites (default: the
    camera swath at that altitude); budget_fill: share of each budget the routes may use (the rest is
    slack for smoothing and detours); max_sites: upper bound on candidate sites."""

    alt_agl_m: float = 40.0
    site_spacing_m: float | None = None
    budget_fill: float = 0.85
    max_sites: int = 600


def swath_m(alt_agl_m: float, fov_deg: float) -> float:
    """Ground width seen by a downward camera: ``2 h tan(fov / 2)``."""
    return float(2.0 * alt_agl_m * np.tan(np.radians(fov_deg) / 2.0))


def select_sites(
    value: FloatArray, grid: GridSpec, spacing_m: float, rules: FlightRules, max_sites: int
) -> tuple[FloatArray, FloatArray]:
    """Greedy non-maximum suppression on the smoothed value map: ``(sites (K, 2), values (K,))``."""
    smooth = gaussian_smooth(value, max(spacing_m / grid.resolution_m / 2.0, 0.5))
    centres = grid.cell_centres_enu_m()
    flat = smooth.ravel().copy()
    ok = rules.valid_points(np.column_stack([centres, np.full(len(centres), rules.alt_min_agl_m)]))
    flat[~ok] = 0.0
    sites: list[FloatArray] = []
    values: list[float] = []
    floor = flat.max() * 1e-3
    cells = flat.reshape(grid.n_y, grid.n_x)  # a view: suppressing cells zeroes ``flat``
    centres_yx = centres.reshape(grid.n_y, grid.n_x, 2)
    reach = int(np.ceil(spacing_m / grid.resolution_m)) + 1  # cells beyond this are farther than spacing_m
    while len(sites) < max_sites:
        i = int(np.argmax(flat))
        if flat[i] <= floor:
            break
        sites.append(centres[i])
        values.append(float(flat[i]))
        iy, ix = divmod(i, grid.n_x)
        ys, xs = slice(max(iy - reach, 0), iy + reach + 1), slice(max(ix - reach, 0), ix + reach + 1)
        window = cells[ys, xs]
        window[np.linalg.norm(centres_yx[ys, xs] - centres[i], axis=2) < spacing_m] = 0.0
    return np.asarray(sites).reshape(-1, 2), np.asarray(values)


def team_routes(
    starts: FloatArray, ends: FloatArray, budgets_m: FloatArray, sites: FloatArray, values: FloatArray
) -> list[FloatArray]:
    """One ``(k, 2)`` route per UAV from its start through chosen sites to its end (orienteering).

    Greedy insertion favours routes that already pass near a site, so a UAV that launches and lands at one
    point may get none while others fill up; then every route is first given its own best site, so that no
    UAV with a budget is left flying nowhere."""
    routes = _orienteer(starts, ends, budgets_m, sites, values, one_each=False)
    if any(len(r) == 2 for r in routes) and len(sites) >= len(routes):
        routes = _orienteer(starts, ends, budgets_m, sites, values, one_each=True)
    return [np.asarray(r) for r in routes]


def _orienteer(
    starts: FloatArray, ends: FloatArray, budgets_m: FloatArray, sites: FloatArray, values: FloatArray, one_each: bool
) -> list[list[FloatArray]]:
    routes = [[s, e] for s, e in zip(starts, ends, strict=True)]
    free = list(range(len(sites)))
    if one_each:
        for u in range(len(routes)):
            _insert_sites(routes, budgets_m, sites, values, free, only=u, limit=1)
    for _ in range(3):
        _insert_sites(routes, budgets_m, sites, values, free)
        routes = [_two_opt(r) for r in routes]
    return routes


def _insert_sites(
    routes: list[list[FloatArray]],
    budgets_m: FloatArray,
    sites: FloatArray,
    values: FloatArray,
    free: list[int],
    only: int | None = None,
    limit: int | None = None,
) -> None:
    """Insert free sites, best value per metre first, while they fit (into route ``only``, at most ``limit``)."""
    lengths = [_length(r) for r in routes]
    inserted = 0
    while free and (limit is None or inserted < limit):
        best = None
        cand = np.asarray(free)
        p = sites[cand]
        for u, route in enumerate(routes):
            if only is not None and u != only:
                continue
            r = np.asarray(route)
            a, b = r[:-1], r[1:]
            extra = (
                np.linalg.norm(p[:, None] - a[None], axis=2)
                + np.linalg.norm(p[:, None] - b[None], axis=2)
                - np.linalg.norm(b - a, axis=1)[None]
            )  # (K, legs)
            leg = np.argmin(extra, axis=1)
            cost = extra[np.arange(len(cand)), leg]
            fits = lengths[u] + cost <= budgets_m[u]
            if not fits.any():
                continue
            ratio = np.where(fits, values[cand] / np.maximum(cost, 1.0), -np.inf)
            k = int(np.argmax(ratio))
            if best is None or ratio[k] > best[0]:
                best = (float(ratio[k]), u, int(leg[k]), int(cand[k]), float(cost[k]))
        if best is None:
            return
        _, u, leg_index, site, cost = best
        routes[u].insert(leg_index + 1, sites[site])
        lengths[u] += cost
        free.remove(site)
        inserted += 1


def _two_opt(route: list[FloatArray]) -> list[FloatArray]:
    """Reverse sub-sequences while that shortens the route (end points fixed)."""
    r = np.asarray(route)
    improved = True
    while improved and len(r) > 3:
        improved = False
        for i in range(1, len(r) - 2):
            a, b = r[i - 1], r[i]
            c, d = r[i + 1 :][:-1], r[i + 2 :]
            gain = (
                np.linalg.norm(a - b)
                + np.linalg.norm(c - d, axis=1)
                - np.linalg.norm(a - c, axis=1)
                - np.linalg.norm(b - d, axis=1)
            )
            j = int(np.argmax(gain))
            if gain[j] > 1e-6:
                r[i : i + j + 2] = r[i : i + j + 2][::-1].copy()
                improved = True
    return list(r)


def _length(route: list[FloatArray]) -> float:
    r = np.asarray(route)
    return float(np.linalg.norm(np.diff(r, axis=0), axis=1).sum())
