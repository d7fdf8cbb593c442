"""Belief-shaped parallel track: lanes one swath apart over the densest part of the belief, not over a box.

The optimal allocation of search effort (Koopman, Stone; :mod:`planner.search_bound`) spends the team's effort
on the cells where the person is most likely and the searchers leave most unfound, wherever they lie: a ring
round the LKP with the searchers' sectors cut out is not a box. This pattern flies that allocation's support:

1. **Density.** Every particle's weight times what the anticipated searchers leave unfound,
   ``w_i exp(-Lambda_i)``, pooled over the flight window's snapshots, binned into cells one lane spacing across
   and one lane spacing along the lanes (lanes along ``direction_deg``), smoothed over one cell.
2. **Region.** The ``k`` densest cells. Each row of cells (one lane) is flown from its first region cell to its
   last: a lane per row, the rows' lanes split between the UAVs in contiguous strips, then balanced (the most
   loaded UAV, by route over cap, hands a lane to a neighbour while that lowers the pair's larger load).
3. **Size.** ``k`` is the most cells for which every UAV's route ``start -> its lanes (boustrophedon) -> end``
   fits its cap; then each UAV's lanes are lengthened or shortened about their centres
   (:func:`planner.pattern_fit.fit_route`) until its flown curve uses its cap. Where every cell fits, the
   belief has no densest part to choose and the seed is refused (:func:`plan_belief_track`).

Lanes stay in the area, so a UAV whose strip is too short for its budget (its lanes already span the area, and
moving a lane to it would overload a neighbour) flies less than its cap: such a seed scores lower and loses.
It is a seed of the ``pos`` planner (scored by POS like the classic patterns), not a classic pattern: a pilot
without our belief cannot fly it, so it is never a baseline.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter

from planner.context import PlanningContext
from planner.errors import NoFeasiblePathError
from planner.pattern_fit import caps_m, fit_route, largest_count, pattern_altitude_m, pattern_area, swath_spacing_m
from planner.pattern_geometry import clamp_to, order_across, sweep_route, unit
from planner.pattern_lanes import route_length_m
from planner.pipeline import finish
from planner.plan import PlanResult
from planner.pos import Particles
from planner.safety import FlightRules
from planner.scenario import UavSpec

FloatArray = NDArray[np.float64]
PLANAR_SHARE = 0.97  # the team's region is sized to this share of each cap in planar length (turns add the rest)
LENGTHEN_M = 400.0  # how far past the region each lane may be lengthened to use what is left of a cap


@dataclass(frozen=True)
class DensityRows:
    """Belief density in square cells of side ``cell_m`` (one lane spacing), ``density[row, col]``, a row per
    lane; cell ``(r, c)`` is centred at ``u0 + (c + 0.5) cell_m`` along ``direction`` and ``v0 + (r + 0.5) cell_m``
    across (along ``normal``)."""

    density: FloatArray
    direction: FloatArray
    normal: FloatArray
    u0: float
    v0: float
    cell_m: float


def belief_density(
    particles: Particles, direction_deg: float, spacing_m: float, extent_m: tuple[float, float, float, float]
) -> DensityRows:
    """What the UAVs can still find, per cell (see the module docstring), lanes along ``direction_deg``."""
    direction, normal = unit(direction_deg), unit(direction_deg + 90.0)
    x0, x1, y0, y1 = extent_m
    corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    u, v = corners @ direction, corners @ normal
    cols = max(int(np.ceil((u.max() - u.min()) / spacing_m)), 1)
    rows = max(int(np.ceil((v.max() - v.min()) / spacing_m)), 1)
    weight = (particles.weight * torch.exp(-particles.searcher_hazard)).numpy()
    xy = particles.positions_enu_m.numpy()  # (n_t, n, 2): every snapshot of the window counts alike
    pu, pv = (xy @ direction).ravel(), (xy @ normal).ravel()
    w = np.broadcast_to(weight, xy.shape[:2]).ravel() / xy.shape[0]
    hist, _, _ = np.histogram2d(
        pv, pu, bins=(rows, cols), range=((v.min(), v.min() + rows * spacing_m), (u.min(), u.min() + cols * spacing_m)),
        weights=w,
    )  # fmt: skip
    return DensityRows(gaussian_filter(hist, 1.0), direction, normal, float(u.min()), float(v.min()), spacing_m)


def region_lanes(rows: DensityRows, n_cells: int, area_enu_m: FloatArray) -> list[FloatArray]:
    """``(2, 2)`` lanes over the ``n_cells`` densest cells, one per row that has any, in order across; each
    from the row's first region cell to its last, kept inside ``area_enu_m``."""
    d = rows.density
    order = np.argsort(d, axis=None, kind="stable")[::-1][:n_cells]
    r_idx, c_idx = np.unravel_index(order, d.shape)
    lanes = []
    for r in np.unique(r_idx):
        cs = c_idx[r_idx == r]
        v = rows.v0 + (r + 0.5) * rows.cell_m
        a, b = rows.u0 + cs.min() * rows.cell_m, rows.u0 + (cs.max() + 1) * rows.cell_m
        ends = np.array([a * rows.direction + v * rows.normal, b * rows.direction + v * rows.normal])
        lanes.append(clamp_to(ends, area_enu_m))
    return [lane for lane in lanes if np.linalg.norm(lane[1] - lane[0]) > 1.0]


def flyable(lanes: list[FloatArray], rules: FlightRules, step_m: float = 2.0) -> list[FloatArray]:
    """``lanes`` with their ends pulled back along the lane out of the no-fly zones (by the rules' margin and
    ``step_m`` more); a lane wholly inside a zone is dropped. A zone in the middle of a lane is left to the
    detours of :func:`planner.pattern_fit.route_chain`."""
    if len(rules.radii_m) == 0 or not lanes:
        return lanes
    ends = np.concatenate(lanes)
    if np.all(rules.nfz_clearance_m(ends) >= rules.margin_m + step_m):  # the usual case: no end in a zone
        return lanes
    out = []
    for a, b in lanes:
        n = max(int(np.ceil(np.linalg.norm(b - a) / step_m)), 1) + 1
        pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
        ok = np.flatnonzero(rules.nfz_clearance_m(pts) >= rules.margin_m + step_m)
        if len(ok) >= 2:
            out.append(np.array([pts[ok[0]], pts[ok[-1]]]))
    return out


def split_strips(lanes: list[FloatArray], n: int, turn_m: float) -> list[list[FloatArray]]:
    """``lanes`` (in order across) cut into ``n`` contiguous strips of about equal flying (lane + one turn)."""
    if n <= 1:
        return [lanes]
    work = np.array([np.linalg.norm(lane[1] - lane[0]) + turn_m for lane in lanes])
    cum = np.concatenate([[0.0], np.cumsum(work)])
    cuts = [int(np.argmin(np.abs(cum - cum[-1] * k / n))) for k in range(1, n)]  # the nearest lane boundary
    bounds = [0, *cuts, len(lanes)]
    return [lanes[bounds[k] : bounds[k + 1]] for k in range(n)]


def balanced(
    strips: list[list[FloatArray]], load: Callable[[int, list[FloatArray]], float], rounds: int = 200
) -> list[list[FloatArray]]:
    """``strips`` with lanes moved across the boundaries between neighbours until the most loaded strip
    (``load(j, lanes)``: its route over its UAV's cap) can lose no lane to a neighbour without the pair's
    larger load growing: UAVs with longer transits get fewer lanes."""
    parts = [list(p) for p in strips]
    loads = [load(j, p) for j, p in enumerate(parts)]
    for _ in range(rounds):
        j = int(np.argmax(loads))
        best: tuple[float, int, list[FloatArray], list[FloatArray]] | None = None
        for nb in (j - 1, j + 1):
            if not 0 <= nb < len(parts) or not parts[j]:
                continue
            mine, theirs = (
                (parts[j][1:], [*parts[nb], parts[j][0]]) if nb < j else (parts[j][:-1], [parts[j][-1], *parts[nb]])
            )
            worst = max(load(j, mine), load(nb, theirs))
            if worst < loads[j] - 1e-9 and (best is None or worst < best[0]):
                best = (worst, nb, mine, theirs)
        if best is None:
            break
        _, nb, parts[j], parts[nb] = best
        loads[j], loads[nb] = load(j, parts[j]), load(nb, parts[nb])
    return parts


def resized(lanes: list[FloatArray], size: float, area_enu_m: FloatArray) -> list[FloatArray]:
    """Each lane scaled about its centre by ``size`` (``size <= 1``), or lengthened by ``(size - 1) LENGTHEN_M``
    at both ends (``size > 1``), kept inside ``area_enu_m``."""
    out = []
    for a, b in lanes:
        c, half = 0.5 * (a + b), 0.5 * (b - a)
        length = float(np.linalg.norm(half))
        scale = size if size <= 1.0 else 1.0 + (size - 1.0) * LENGTHEN_M / max(length, 1e-9)
        out.append(clamp_to(np.array([c - scale * half, c + scale * half]), area_enu_m))
    return out


class _Layout:
    """The lanes of one spacing: the belief's cells, and for ``k`` of its densest cells the UAVs' strips."""

    def __init__(self, ctx: PlanningContext, particles: Particles, direction_deg: float, spacing_m: float,
                 caps: list[float]) -> None:  # fmt: skip
        self.ctx, self.spacing_m, self.caps = ctx, spacing_m, caps
        self.area = pattern_area(ctx)
        self.rows = belief_density(particles, direction_deg, spacing_m, ctx.rules.extent_m)
        self.uavs = ctx.world.scenario.uav_team.uavs
        mids = np.array([0.5 * (u.start_enu_m + u.end_enu_m) for u in self.uavs]).reshape(-1, 2)
        self.strip_of = order_across(mids, self.rows.normal)
        self.owner = {int(j): i for i, j in enumerate(self.strip_of)}  # strip -> the UAV flying it
        self.positive = int(np.count_nonzero(self.rows.density > 0))

    def load(self, strip: int, lanes: list[FloatArray]) -> float:
        u = self.uavs[self.owner[strip]]
        return route_length_m(u, sweep_route(u.start_enu_m, lanes, u.end_enu_m)) / self.caps[self.owner[strip]]

    def strips(self, k: int) -> list[list[FloatArray]]:
        lanes = flyable(region_lanes(self.rows, k, self.area), self.ctx.rules)
        return balanced(split_strips(lanes, len(self.uavs), self.spacing_m), self.load)

    def team_fits(self, k: int) -> bool:
        return all(self.load(j, part) <= PLANAR_SHARE for j, part in enumerate(self.strips(k)))


def plan_belief_track(
    ctx: PlanningContext,
    particles: Particles,
    alt_agl_m: float,
    rng: np.random.Generator,
    direction_deg: float = 0.0,
) -> PlanResult:
    """Lanes one swath apart along ``direction_deg`` over the densest cells of ``particles``' belief, one
    contiguous strip per UAV, every UAV's flown curve sized to its cap (module docstring).

    Where the budget covers every cell of the belief at that spacing there is no densest part to choose: the
    seed is refused (:class:`NoFeasiblePathError`) and the area-wide patterns, which fill the budget, seed the
    planner instead. Drawing the lanes closer there was tried: on ``paper`` (a 400 m box flown twice over) the
    planner then picked 60 m lanes 0.8 swath apart, 2 % more found under the calibrated detection curve (42.2
    against 41.2 %) and 5-7 % less under the uncalibrated one (``bench paper``, 10 seeds)."""
    t0 = time.perf_counter()
    h = pattern_altitude_m(ctx, alt_agl_m)
    caps = caps_m(ctx)
    layout = _Layout(ctx, particles, direction_deg, swath_spacing_m(ctx, h), caps)
    if layout.positive == 0:
        raise NoFeasiblePathError("belief track: the belief has no mass the UAVs could still find in the area")
    if layout.team_fits(layout.positive):  # one layout decides it (a search for k would build ~log2 n of them)
        raise NoFeasiblePathError(
            f"belief track at {h:g} m: the budgets cover the whole belief, so it has no densest part to fly"
        )
    parts = layout.strips(largest_count(layout.team_fits, 1, layout.positive - 1))
    cps = []
    for u, j, cap in zip(layout.uavs, layout.strip_of, caps, strict=True):
        mine = parts[int(j)]

        def route(size: float, u: UavSpec = u, mine: list[FloatArray] = mine) -> FloatArray:
            return sweep_route(u.start_enu_m, flyable(resized(mine, size, layout.area), ctx.rules), u.end_enu_m)

        cps.append(fit_route(ctx, u, route, 2.0, h, cap, rng, lane_route=True))
    return finish(ctx, "belief_track", cps, t0, False, 0)
