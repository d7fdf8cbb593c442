"""Adam over the UAV path variables, with a time budget, a stop callable and the best feasible result.

The objective is passed in (search and scoring stay apart). The optimiser keeps the best iterate that
passes ``is_feasible`` (the exact safety checks), checking only candidates that beat the best so far
(the paper's delayed collision checking); running out of time or being stopped is a normal outcome
(``stopped_early``), not an error.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch
from numpy.typing import NDArray

from planner.chain import Chain, ChainVariables
from planner.params import AdamParams

logger = logging.getLogger(__name__)
Tensor = torch.Tensor
FloatArray = NDArray[np.float64]
Objective = Callable[[list[Tensor]], tuple[Tensor, Tensor]]  # control points -> (total, score to keep best of)
Feasibility = Callable[[list[FloatArray]], bool]
StopFn = Callable[[], bool]
ProgressFn = Callable[[float], None]


@dataclass
class OptimiseResult:
    """Best feasible control polygons found, with the run's history."""

    control_points: list[FloatArray]
    best_score: float
    initial_score: float
    iterations: int
    stopped_early: bool
    history: list[float] = field(default_factory=list)


def adam_optimise(
    chains: list[Chain],
    initial: list[FloatArray],
    objective: Objective,
    is_feasible: Feasibility,
    params: AdamParams,
    should_stop: StopFn | None = None,
    progress: ProgressFn | None = None,
) -> OptimiseResult:
    """Minimise ``objective`` from ``initial`` (which must be feasible) over the chains' variables."""
    variables = [c.variables_from_control_points(cp) for c, cp in zip(chains, initial, strict=True)]
    opt = _Adam(_groups(variables, params))
    best_cps = [np.asarray(cp, dtype=np.float64) for cp in initial]
    with torch.no_grad():
        _, score0 = objective(_control_points(chains, variables))
    best = initial_score = float(score0)
    started, last_gain, it = time.perf_counter(), 0, 0
    reference = best  # best score when progress was last declared: gains are cumulative
    history: list[float] = []
    stopped = False
    while it < params.max_iterations:
        if time.perf_counter() - started > params.time_budget_s or (should_stop is not None and should_stop()):
            stopped = True
            break
        it += 1
        opt.zero_grad()
        cps = _control_points(chains, variables)
        total, score = objective(cps)
        total.backward()
        opt.step()
        history.append(float(total.detach()))
        if float(score.detach()) < best:  # delayed checking: only candidates that would become the best
            candidate = [c.detach().numpy().copy() for c in cps]
            if is_feasible(candidate):
                best, best_cps = float(score.detach()), candidate
                if best < reference * (1 - 1e-3):
                    last_gain, reference = it, best
        if it - last_gain > params.patience:
            break
        if progress is not None and it % 5 == 0:
            progress(min(1.0, max(it / params.max_iterations, (time.perf_counter() - started) / params.time_budget_s)))
    logger.debug("adam: %d iterations, score %.5f -> %.5f", it, initial_score, best)
    return OptimiseResult(best_cps, best, initial_score, it, stopped, history)


def _groups(variables: list[ChainVariables], p: AdamParams) -> list[tuple[list[Tensor], float]]:
    xy = [t for v in variables for t in (v.joints_xy, v.tangents_xy)]
    alt = [t for v in variables for t in (v.alt_raw, v.alt_tangent_raw)]
    return [(xy, p.lr_xy_m), (alt, p.lr_alt)]


class _Adam:
    """Adam (Kingma & Ba 2014), no weight decay (it would pull paths toward the frame origin).

    Written out rather than taken from ``torch.optim``, whose first use imports torch's compiler stack
    (over a second here) for nothing this planner needs.
    """

    def __init__(self, groups: list[tuple[list[Tensor], float]], betas: tuple[float, float] = (0.9, 0.999)) -> None:
        self.groups = groups
        self.b1, self.b2 = betas
        self.m = [torch.zeros_like(t) for ts, _ in groups for t in ts]
        self.v = [torch.zeros_like(t) for ts, _ in groups for t in ts]
        self.t = 0

    def zero_grad(self) -> None:
        for ts, _ in self.groups:
            for t in ts:
                t.grad = None

    @torch.no_grad()
    def step(self) -> None:
        self.t += 1
        c1, c2 = 1 - self.b1**self.t, 1 - self.b2**self.t
        k = 0
        for ts, lr in self.groups:
            for t in ts:
                g = t.grad if t.grad is not None else torch.zeros_like(t)
                self.m[k].mul_(self.b1).add_(g, alpha=1 - self.b1)
                self.v[k].mul_(self.b2).addcmul_(g, g, value=1 - self.b2)
                t.sub_(lr * (self.m[k] / c1) / (torch.sqrt(self.v[k] / c2) + 1e-8))
                k += 1


def _control_points(chains: list[Chain], variables: list[ChainVariables]) -> list[Tensor]:
    return [c.control_points(v) for c, v in zip(chains, variables, strict=True)]
