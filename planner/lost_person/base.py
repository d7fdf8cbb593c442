"""The lost-person model interface and its output: walker positions over time."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from planner.errors import require
from planner.terrain import Terrain

FloatArray = NDArray[np.float64]
ProgressFn = Callable[[float], None]


@dataclass(frozen=True, slots=True)
class WalkerTracks:
    """Monte Carlo lost-person positions over time.

    times_s: ``(n_t,)`` increasing snapshot times, seconds since the LKP.
    positions_enu_m: ``(n_t, n_walkers, 2)`` positions in the local frame, metres (float32 to save memory).
    model_name: which model produced them.
    """

    times_s: FloatArray
    positions_enu_m: NDArray[np.float32]
    model_name: str

    def __post_init__(self) -> None:
        require(self.positions_enu_m.ndim == 3, "positions_enu_m", "must be (n_t, n_walkers, 2)")
        require(
            self.positions_enu_m.shape[0] == len(self.times_s),
            "positions_enu_m",
            f"has {self.positions_enu_m.shape[0]} snapshots for {len(self.times_s)} times",
        )

    @property
    def n_walkers(self) -> int:
        return int(self.positions_enu_m.shape[1])

    def subset(self, pick: NDArray[np.int64]) -> WalkerTracks:
        """The walkers ``pick`` (indices), their whole tracks."""
        return WalkerTracks(self.times_s, self.positions_enu_m[:, pick], self.model_name)

    def positions_at(self, time_s: float) -> FloatArray:
        """``(n_walkers, 2)`` positions at ``time_s``, linear between snapshots, clamped at the ends."""
        t = self.times_s
        if time_s <= t[0]:
            return self.positions_enu_m[0].astype(np.float64)
        if time_s >= t[-1]:
            return self.positions_enu_m[-1].astype(np.float64)
        k = int(np.searchsorted(t, time_s, side="right")) - 1
        w = (time_s - t[k]) / (t[k + 1] - t[k])
        p0 = self.positions_enu_m[k].astype(np.float64)
        p1 = self.positions_enu_m[k + 1].astype(np.float64)
        return np.asarray((1.0 - w) * p0 + w * p1)


class LostPersonModel(Protocol):
    """Anything that can simulate ``n_walkers`` independent lost persons from the LKP.

    Implementations are vectorised over walkers, draw all randomness from ``rng`` and never touch
    global random state; swapping one for another needs no change elsewhere.
    """

    @property
    def name(self) -> str: ...

    def simulate(
        self,
        terrain: Terrain,
        lkp_enu_m: FloatArray,
        n_walkers: int,
        times_s: FloatArray,
        rng: np.random.Generator,
        progress: ProgressFn | None = None,
    ) -> WalkerTracks:
        """Positions at each of ``times_s`` (seconds since the LKP, increasing, >= 0)."""
        ...


def snapshot_times_s(end_s: float, interval_s: float) -> FloatArray:
    """``0, interval, 2 * interval, ...`` up to and including ``end_s``."""
    require(interval_s > 0, "lost_person.snapshot_interval_s", f"must be > 0 s, got {interval_s} s")
    n = int(np.ceil(end_s / interval_s - 1e-9))
    times = np.arange(n + 1, dtype=np.float64) * interval_s
    times[-1] = max(end_s, 0.0)
    return times


def check_simulation_inputs(n_walkers: int, times_s: FloatArray) -> None:
    require(n_walkers >= 1, "lost_person.walkers", f"must be >= 1, got {n_walkers}")
    require(len(times_s) >= 1, "times_s", "needs at least one snapshot time")
    require(bool(np.all(np.diff(times_s) > 0)), "times_s", "must be strictly increasing")
    require(float(times_s[0]) >= 0.0, "times_s", f"must start at >= 0 s, got {float(times_s[0])} s")
