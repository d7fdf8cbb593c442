"""An agent-based lost-person model in the spirit of Hashimoto et al. (2019, 2022), used by the evaluator.

Each walker takes one step of ``step_m`` (or stays) per time step, choosing a behaviour from a mixture
and holding it for ``hold_steps`` steps:

* ``random_walk``: a uniformly random one of the 8 compass directions, or staying put;
* ``direction``: straight on along its current heading;
* ``route``: the lowest of forward-left / forward / forward-right (drainages and valleys act as routes);
* ``view``: the highest of the 8 neighbours (view enhancing);
* ``stay``: no move;
* ``backtrack``: back along the reverse of its heading.

Walkers stop for good after a Weibull mobile time. It deliberately shares no machinery with the two
planning models, so a plan judged on it is judged on a lost person it was not planned for.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.errors import require
from planner.lost_person.base import ProgressFn, WalkerTracks, check_simulation_inputs
from planner.terrain import Terrain

FloatArray = NDArray[np.float64]
BEHAVIOURS = ("random_walk", "direction", "route", "view", "stay", "backtrack")
_DIRS = np.array([[np.cos(a), np.sin(a)] for a in np.arange(8) * np.pi / 4])


@dataclass(frozen=True, slots=True)
class AgentParams:
    """weights: probability of each behaviour (order of ``BEHAVIOURS``); step_m and step_s: one move;
    hold_steps: how long a behaviour lasts; mobile_time_scale_s, mobile_time_shape: Weibull stop time."""

    weights: tuple[float, ...] = (0.20, 0.40, 0.15, 0.07, 0.10, 0.08)
    step_m: float = 6.67
    step_s: float = 8.0
    hold_steps: int = 20
    mobile_time_scale_s: float = 3.0 * 3600.0
    mobile_time_shape: float = 0.8

    def __post_init__(self) -> None:
        w = np.asarray(self.weights)
        require(w.shape == (len(BEHAVIOURS),), "weights", f"needs {len(BEHAVIOURS)} weights")
        require(bool(np.all(w >= 0)) and float(w.sum()) > 0, "weights", "must be >= 0, not all 0")
        require(self.step_m > 0 and self.step_s > 0, "step_m", "step length and time must be > 0")
        require(self.hold_steps >= 1, "hold_steps", "must be >= 1")


@dataclass(frozen=True, slots=True)
class AgentBasedModel:
    """Vectorised behaviour-mixture walkers on continuous positions."""

    params: AgentParams = AgentParams()

    @property
    def name(self) -> str:
        return "agent"

    def simulate(
        self,
        terrain: Terrain,
        lkp_enu_m: FloatArray,
        n_walkers: int,
        times_s: FloatArray,
        rng: np.random.Generator,
        progress: ProgressFn | None = None,
    ) -> WalkerTracks:
        check_simulation_inputs(n_walkers, times_s)
        p = self.params
        weights = np.asarray(p.weights) / np.sum(p.weights)
        x = np.tile(np.asarray(lkp_enu_m, dtype=np.float64), (n_walkers, 1))
        heading = rng.integers(0, 8, n_walkers)
        behaviour = rng.choice(len(BEHAVIOURS), n_walkers, p=weights)
        stop_s = p.mobile_time_scale_s * rng.weibull(p.mobile_time_shape, n_walkers)
        out = np.empty((len(times_s), n_walkers, 2), dtype=np.float32)
        n_steps = int(np.ceil(float(times_s[-1]) / p.step_s))
        k = 0
        for step in range(n_steps + 1):
            t = step * p.step_s
            while k < len(times_s) and times_s[k] <= t + 1e-9:
                out[k] = x
                k += 1
            if step % p.hold_steps == 0:
                behaviour = rng.choice(len(BEHAVIOURS), n_walkers, p=weights)
            move, heading = _moves(terrain, x, heading, behaviour, p.step_m, rng)
            x = x + np.where((t < stop_s)[:, None], move, 0.0)
            if progress is not None and step % 200 == 0:
                progress(step / max(n_steps, 1))
        return WalkerTracks(np.asarray(times_s, dtype=np.float64), out, self.name)


def _moves(
    terrain: Terrain,
    x: FloatArray,
    heading: NDArray[np.int64],
    behaviour: NDArray[np.int64],
    step_m: float,
    rng: np.random.Generator,
) -> tuple[FloatArray, NDArray[np.int64]]:
    n = len(x)
    new_heading = heading.copy()
    rw = behaviour == 0
    new_heading[rw] = rng.integers(0, 8, int(rw.sum()))
    route = behaviour == 2
    if route.any():
        new_heading[route] = _pick(terrain, x[route], heading[route], (-1, 0, 1), step_m, lowest=True)
    view = behaviour == 3
    if view.any():
        new_heading[view] = _pick(terrain, x[view], heading[view], tuple(range(8)), step_m, lowest=False)
    back = behaviour == 5
    new_heading[back] = (heading[back] + 4) % 8
    still = (behaviour == 4) | (rw & (rng.random(n) < 1.0 / 9.0))
    move = _DIRS[new_heading] * step_m
    move[still] = 0.0
    # Backtracking does not turn the walker around for good.
    kept_heading = np.where(back, heading, new_heading)
    return move, kept_heading


def _pick(
    terrain: Terrain, x: FloatArray, heading: NDArray[np.int64], offsets: tuple[int, ...], step_m: float, lowest: bool
) -> NDArray[np.int64]:
    options = (heading[:, None] + np.asarray(offsets)[None, :]) % 8
    ends = x[:, None, :] + _DIRS[options] * step_m
    z = terrain.elevation_at(ends.reshape(-1, 2)).reshape(len(x), len(offsets))
    z = z + 1e-6 * np.arange(len(offsets))[None, :]  # deterministic tie-break
    choice = np.argmin(z, axis=1) if lowest else np.argmax(z, axis=1)
    return np.asarray(options[np.arange(len(x)), choice])
