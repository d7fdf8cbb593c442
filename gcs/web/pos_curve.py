"""The latest plan's probability of success (POS) over time, for the page's curve.

The plan document carries no POS curve, so it is computed here from what the daemon has: the belief the plan
was made on (:func:`gcs.web.sources.belief_grid`, a probability per cell) and the plan's UAV paths (vertices
with times and heights above ground), with the planner's detection model (``[planner.detection]``): each
vertex adds to every cell under its square camera footprint (half-width ``h tan(fov / 2)``) the hazard
``-ln(1 - p(h)) ds / (2 half)``, so one pass over a cell adds ``-ln(1 - p(h))``, and
``POS(t) = sum_cells p_cell (1 - exp(-H_cell(t)))``. UAVs only (the ground searchers' share is not counted) and
the person held still at the belief: a display of how the plan gathers probability, not the evaluator's POS.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from gcs.geo.frames import frame_at
from gcs.web.sources import BeliefGrid
from planner.params import DetectionModel

CURVE_POINTS = 60
FloatArray = NDArray[np.float64]


def _path_hazards(
    xy_m: FloatArray, times_s: FloatArray, agl_m: FloatArray, belief: BeliefGrid, detection: DetectionModel
) -> tuple[FloatArray, NDArray[np.int64], FloatArray]:
    """``(time, cell, hazard)`` of every (vertex, cell under its footprint) pair of one path."""
    grid = belief.grid
    ds = np.r_[0.0, np.linalg.norm(np.diff(xy_m, axis=0), axis=1)]
    half = np.maximum(agl_m, 1.0) * detection.half_tan
    rate = -np.log1p(-detection.pass_probability(agl_m)) * ds / (2.0 * half)
    reach = int(np.ceil(half.max() / grid.resolution_m)) + 1
    off = np.arange(-reach, reach + 1)
    ox, oy = (a.ravel() for a in np.meshgrid(off, off))
    cx = np.floor((xy_m[:, 0] - grid.x0_m) / grid.resolution_m).astype(np.int64)[:, None] + ox
    cy = np.floor((xy_m[:, 1] - grid.y0_m) / grid.resolution_m).astype(np.int64)[:, None] + oy
    centre_x = grid.x0_m + (cx + 0.5) * grid.resolution_m
    centre_y = grid.y0_m + (cy + 0.5) * grid.resolution_m
    under = (np.abs(centre_x - xy_m[:, :1]) <= half[:, None]) & (np.abs(centre_y - xy_m[:, 1:]) <= half[:, None])
    under &= (cx >= 0) & (cx < grid.n_x) & (cy >= 0) & (cy < grid.n_y)
    vertex = np.nonzero(under)[0]
    return times_s[vertex], (cy * grid.n_x + cx)[under], rate[vertex]


def pos_curve(document: dict[str, Any], belief: BeliefGrid, detection: DetectionModel) -> dict[str, Any] | None:
    """``{"times_s", "pos", "final_pos", "basis"}`` for ``document``'s UAV paths on ``belief``; ``None`` when the
    plan has no UAV path."""
    frame = frame_at(belief.origin)
    parts = []
    for f in document.get("features", []):
        props = f.get("properties", {})
        if props.get("kind") != "uav_path" or len(f["geometry"]["coordinates"]) < 2:
            continue
        coords = np.asarray(f["geometry"]["coordinates"], dtype=np.float64)
        xy = frame.to_enu_m(coords[:, 0], coords[:, 1])
        times = np.asarray(props["times_s"], dtype=np.float64)
        agl = np.asarray(props["alt_agl_m"], dtype=np.float64)
        parts.append(_path_hazards(xy, times, agl, belief, detection))
    if not parts:
        return None
    t = np.concatenate([p[0] for p in parts])
    cell = np.concatenate([p[1] for p in parts])
    hazard = np.concatenate([p[2] for p in parts])
    order = np.argsort(t, kind="stable")
    t, cell, hazard = t[order], cell[order], hazard[order]
    p = belief.probability.ravel() * (1.0 - belief.outside_mass)  # the grid sums to 1: the mass inside it
    samples = np.linspace(0.0, float(t[-1]), CURVE_POINTS) if t.size else np.zeros(1)
    pos = []
    for s in samples:
        k = int(np.searchsorted(t, s, side="right"))
        h = np.bincount(cell[:k], weights=hazard[:k], minlength=p.size)
        pos.append(float(np.sum(p * -np.expm1(-h))))
    return {
        "times_s": [round(float(s), 1) for s in samples],
        "pos": [round(v, 5) for v in pos],
        "final_pos": round(pos[-1], 5),
        "basis": "UAVs only, on the planning belief (person held still), planner detection model",
    }
