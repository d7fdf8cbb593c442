"""The evaluator's geometry and arithmetic: sensor passes over people, then their expected detections.

A *pass* starts when a person comes within a sensor's footprint (the segment the sensor swept over one time
step, against the person's position at the end of the step) after not being in it the step before. Passes are
geometry only, so they are computed once per (people, sensor track) and reused: the same passes are judged
under several detection curves, and the searchers' passes are shared by every plan.

Detection is not drawn at random: each pass detects independently with its probability ``p``, so a person's
chance of still being missed at step ``k`` is the product of ``1 - p`` over their passes up to ``k``, and the
share found by time ``t`` is the mean of ``1 -`` that product over the people. This is the expectation of the
Monte Carlo draw over detections given the people (the same mean, without the detection noise), so plans judged
on the same people differ only by what their sensors did.

Work is cut by time chunks: in each chunk only the people whose bounding box over the chunk meets the sensor's
swept box are measured.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.lost_person import WalkerTracks
from planner.plan import TimedTrack

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
CHUNK_STEPS = 24
_P_CEILING = 1.0 - 1e-12  # a certain detection keeps a finite log
BOX_PAD_M = 0.05  # snapshot boxes grown by this: float32 interpolation may round an ulp past its snapshots


@dataclass(frozen=True, slots=True)
class Population:
    """People on the evaluation time grid.

    times_s: ``(T,)`` seconds since the search start; positions_enu_m: ``(T, n, 2)`` float32, or ``(1, n, 2)``
    for people who do not move; boxes_m: ``(C, 4, n)`` each person's bounding box (min x, min y, max x, max y)
    in each chunk of ``CHUNK_STEPS`` steps."""

    times_s: FloatArray
    positions_enu_m: NDArray[np.float32]
    boxes_m: NDArray[np.float32]

    @property
    def n_people(self) -> int:
        return int(self.positions_enu_m.shape[1])

    def at(self, steps: IntArray, people: IntArray) -> FloatArray:
        """``(len(steps), len(people), 2)`` positions."""
        if self.positions_enu_m.shape[0] == 1:
            return np.broadcast_to(self.positions_enu_m[0, people], (len(steps), len(people), 2)).astype(np.float64)
        return self.positions_enu_m[steps[:, None], people[None, :]].astype(np.float64)


@dataclass(frozen=True, slots=True)
class SnapshotPopulation:
    """People on the evaluation time grid, read from their snapshots only where a sensor needs them: the same
    positions as :class:`Population` (the same float32 arithmetic), without laying every person on every step
    down first. For people measured once (a belief update); :class:`Population` for people judged many times.

    snapshots_m: ``(S, n, 2)``; snapshot ``k (T,)`` before each step and the weight ``w (T,)`` of the next;
    boxes_m: ``(C, 4, n)`` each person's box over the snapshots each chunk reads, grown by ``BOX_PAD_M`` (it
    holds the chunk's positions, which lie between those snapshots: a box too large only adds candidates, whom
    the exact distance test then rejects)."""

    times_s: FloatArray
    snapshots_m: NDArray[np.floating]
    k: IntArray
    w: NDArray[np.float32]
    boxes_m: NDArray[np.float32]

    @property
    def n_people(self) -> int:
        return int(self.snapshots_m.shape[1])

    def at(self, steps: IntArray, people: IntArray) -> FloatArray:
        """``(len(steps), len(people), 2)`` positions."""
        k, p = self.k[steps][:, None], people[None, :]
        return _between(self.snapshots_m[k, p], self.snapshots_m[k + 1, p], self.w[steps]).astype(np.float64)


People = Population | SnapshotPopulation


def _candidates(population: People, chunk: int, lo_m: FloatArray, hi_m: FloatArray) -> IntArray:
    """The people whose box in ``chunk`` meets the box ``lo_m .. hi_m`` ``(2,)`` (compared in float64, as the
    bounds are)."""
    box = population.boxes_m[min(chunk, len(population.boxes_m) - 1)]
    lo, hi = np.asarray(lo_m, dtype=np.float64), np.asarray(hi_m, dtype=np.float64)
    meets = (box[2] >= lo[0]) & (box[3] >= lo[1]) & (box[0] <= hi[0]) & (box[1] <= hi[1])
    return np.flatnonzero(meets)


def _grid_weights(
    people: WalkerTracks, search_start_s: float, times_s: FloatArray
) -> tuple[IntArray, NDArray[np.float32]]:
    """Snapshot ``k`` before each step of ``times_s`` (since the search start) and the next one's weight,
    linear between snapshots and clamped at the ends."""
    t = np.clip(search_start_s + times_s, people.times_s[0], people.times_s[-1])
    k = np.clip(np.searchsorted(people.times_s, t, side="right") - 1, 0, len(people.times_s) - 2)
    span = np.maximum(people.times_s[k + 1] - people.times_s[k], 1e-12)
    return k, np.clip((t - people.times_s[k]) / span, 0.0, 1.0).astype(np.float32)


def _between(a: NDArray[np.floating], b: NDArray[np.floating], w: NDArray[np.float32]) -> NDArray[np.float32]:
    """``(K, m, 2)`` float32 positions ``w`` (one per step) of the way from ``a`` to ``b``: the one expression both
    populations use, so that they agree bit for bit."""
    w3 = w[:, None, None]
    return np.asarray((1.0 - w3) * a + w3 * b, dtype=np.float32)


def _chunks(n_steps: int) -> range:
    return range(-(-n_steps // CHUNK_STEPS))


def moving_population(people: WalkerTracks, search_start_s: float, times_s: FloatArray) -> Population:
    """``people`` (times since the LKP) on the grid ``times_s`` (since the search start), linear between
    snapshots and clamped at the ends."""
    k, w = _grid_weights(people, search_start_s, times_s)
    pos = people.positions_enu_m
    on_grid = _between(pos[k], pos[k + 1], w)
    boxes = [_box(on_grid[c * CHUNK_STEPS : (c + 1) * CHUNK_STEPS]) for c in _chunks(len(times_s))]
    return Population(np.asarray(times_s, dtype=np.float64), on_grid, np.stack(boxes))


def snapshot_population(people: WalkerTracks, search_start_s: float, times_s: FloatArray) -> SnapshotPopulation:
    """:func:`moving_population`'s people, read on demand (:class:`SnapshotPopulation`)."""
    k, w = _grid_weights(people, search_start_s, times_s)
    pos = people.positions_enu_m
    boxes = []
    for c in _chunks(len(times_s)):
        ks = k[c * CHUNK_STEPS : (c + 1) * CHUNK_STEPS]
        boxes.append(_box(pos[int(ks.min()) : int(ks.max()) + 2].astype(np.float32)))
    pad = np.array([-1.0, -1.0, 1.0, 1.0], dtype=np.float32)[None, :, None] * BOX_PAD_M
    return SnapshotPopulation(np.asarray(times_s, dtype=np.float64), pos, k, w, np.stack(boxes) + pad)


def _box(positions_m: NDArray[np.float32]) -> NDArray[np.float32]:
    """``(4, n)`` min x, min y, max x, max y of ``(K, n, 2)`` positions."""
    lo, hi = positions_m.min(axis=0), positions_m.max(axis=0)
    return np.ascontiguousarray(np.concatenate([lo.T, hi.T]))


def static_population(points_enu_m: FloatArray, times_s: FloatArray) -> Population:
    """People standing still at ``(n, 2)`` points."""
    p = np.asarray(points_enu_m, dtype=np.float32)[None]
    return Population(np.asarray(times_s, dtype=np.float64), p, _box(p)[None])


@dataclass(frozen=True, slots=True)
class Passes:
    """Every pass of some sensors over a population: ``step (E,)`` time index, ``person (E,)``, the sensor's
    ``alt_agl_m (E,)`` then (0 for searchers), ``by_uav (E,)``."""

    step: IntArray
    person: IntArray
    alt_agl_m: FloatArray
    by_uav: NDArray[np.bool_]

    @staticmethod
    def none() -> Passes:
        return Passes(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), np.zeros(0, bool))

    @staticmethod
    def join(parts: list[Passes]) -> Passes:
        if not parts:
            return Passes.none()
        return Passes(
            np.concatenate([p.step for p in parts]),
            np.concatenate([p.person for p in parts]),
            np.concatenate([p.alt_agl_m for p in parts]),
            np.concatenate([p.by_uav for p in parts]),
        )


@dataclass(frozen=True, slots=True)
class _Sensor:
    """One sensor on the grid: ``xy (T, 2)``, ``radius_m (T,)``, ``alt_agl_m (T,)``, ``active (T,)``."""

    xy: FloatArray
    radius_m: FloatArray
    alt_agl_m: FloatArray
    active: NDArray[np.bool_]
    is_uav: bool


def _on_grid(track: TimedTrack, times: FloatArray) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    ts = track.times_s
    xy = np.column_stack(
        [np.interp(times, ts, track.positions_enu_m[:, 0]), np.interp(times, ts, track.positions_enu_m[:, 1])]
    )
    return xy, np.maximum(np.interp(times, ts, track.alt_agl_m), 0.0), (times >= ts[0]) & (times <= ts[-1])


def uav_passes(tracks: list[TimedTrack], population: People, camera_fov_deg: float) -> Passes:
    """Passes of UAVs, whose footprint is the disc of radius ``h tan(fov / 2)`` under them."""
    half_tan = float(np.tan(np.radians(camera_fov_deg) / 2.0))
    parts = []
    for track in tracks:
        xy, h, on = _on_grid(track, population.times_s)
        parts.append(_passes(_Sensor(xy, h * half_tan, h, on, True), population))
    return Passes.join(parts)


def searcher_passes(tracks: list[TimedTrack], population: People, radius_m: float) -> Passes:
    """Passes of ground searchers, who see ``radius_m`` around them."""
    parts = []
    for track in tracks:
        xy, _, on = _on_grid(track, population.times_s)
        n = len(population.times_s)
        parts.append(_passes(_Sensor(xy, np.full(n, radius_m), np.zeros(n), on, False), population))
    return Passes.join(parts)


def _passes(sensor: _Sensor, population: People) -> Passes:
    n_t = len(population.times_s)
    was_in = np.zeros(population.n_people, dtype=bool)
    steps: list[IntArray] = []
    people: list[IntArray] = []
    for c in range(-(-n_t // CHUNK_STEPS)):
        ks = np.arange(max(c * CHUNK_STEPS, 1), min((c + 1) * CHUNK_STEPS, n_t))
        found = _chunk_passes(sensor, population, c, ks, was_in) if len(ks) else None
        if found is not None:
            steps.append(found[0])
            people.append(found[1])
    step = np.concatenate(steps) if steps else np.zeros(0, np.int64)
    person = np.concatenate(people) if people else np.zeros(0, np.int64)
    alt = sensor.alt_agl_m[step] if sensor.is_uav else np.zeros(len(step))
    return Passes(step, person, alt, np.full(len(step), sensor.is_uav))


def _chunk_passes(
    sensor: _Sensor, population: People, chunk: int, ks: IntArray, was_in: NDArray[np.bool_]
) -> tuple[IntArray, IntArray] | None:
    """New passes in the steps ``ks`` of one chunk; updates ``was_in`` (inside at the chunk's last step)."""
    on = sensor.active[ks] | sensor.active[ks - 1]
    if not on.any():
        was_in[:] = False
        return None
    a, b = sensor.xy[ks - 1], sensor.xy[ks]
    radius = np.maximum(sensor.radius_m[ks], sensor.radius_m[ks - 1])
    r_max = float(radius[on].max())
    seg_lo = np.minimum(a[on], b[on]).min(axis=0) - r_max
    seg_hi = np.maximum(a[on], b[on]).max(axis=0) + r_max
    cand = _candidates(population, chunk, seg_lo, seg_hi)
    before = was_in[cand]
    was_in[:] = False
    if len(cand) == 0:
        return None
    inside = (_segment_distances(population.at(ks, cand), a, b) <= radius[:, None]) & on[:, None]
    prev = np.vstack([before[None, :], inside[:-1]])
    j, i = np.nonzero(inside & ~prev)
    was_in[cand] = inside[-1]
    return ks[j], cand[i]


def _segment_distances(people: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """``(K, m)`` distance of each person at each step to that step's swept segment ``a[k] -> b[k]``."""
    ab = b - a  # (K, 2)
    denom = np.maximum(np.sum(ab * ab, axis=1), 1e-12)[:, None]
    rel = people - a[:, None, :]
    t = np.clip(np.einsum("kmd,kd->km", rel, ab) / denom, 0.0, 1.0)
    d = rel - t[..., None] * ab[:, None, :]
    return np.asarray(np.sqrt(np.sum(d * d, axis=2)))


@dataclass(frozen=True, slots=True)
class Found:
    """Expected share of a population found: ``found_fraction (T,)`` by each time step, and the share of the
    people whose first detection was by a UAV."""

    found_fraction: FloatArray
    by_uav_fraction: float


def hazard_per_person(
    passes: Passes, n_people: int, uav_p: Callable[[FloatArray], FloatArray], searcher_p: float
) -> FloatArray:
    """``(n_people,)`` each person's total hazard ``sum -ln(1 - p)`` over their passes (by the end of the
    search their found probability is ``1 - exp(-hazard)``, the final value of :func:`expected_found`)."""
    if len(passes.step) == 0:
        return np.zeros(n_people)
    p = np.where(passes.by_uav, uav_p(passes.alt_agl_m), searcher_p)
    hazard = np.bincount(passes.person, weights=-np.log1p(-np.minimum(p, _P_CEILING)), minlength=n_people)
    return hazard.astype(np.float64)


def searcher_hazard_per_person(
    tracks: list[TimedTrack],
    people: WalkerTracks,
    search_start_s: float,
    times_s: FloatArray,
    radius_m: float,
    searcher_p: float,
    chunk: int = 5000,
) -> FloatArray:
    """``(n,)`` the hazard ``-ln(1 - searcher_p)`` per pass that searchers seeing ``radius_m`` put on each of
    ``people`` (times since the LKP) over the grid ``times_s`` (since the search start), ``chunk`` people at a
    time to bound the memory."""
    out = np.zeros(people.n_walkers)
    for lo in range(0, people.n_walkers, chunk):
        part = WalkerTracks(people.times_s, people.positions_enu_m[:, lo : lo + chunk], people.model_name)
        population = snapshot_population(part, search_start_s, times_s)
        passes = searcher_passes(tracks, population, radius_m)
        out[lo : lo + chunk] = hazard_per_person(passes, population.n_people, np.zeros_like, searcher_p)
    return out


def expected_found(
    passes: Passes, n_people: int, n_steps: int, uav_p: Callable[[FloatArray], FloatArray], searcher_p: float
) -> Found:
    """Each person's miss probability is the product of ``1 - p`` over their passes; this sums, step by step,
    what each pass adds to the chance of having been found. Within one step a UAV's pass counts first."""
    if len(passes.step) == 0 or n_people == 0:
        return Found(np.zeros(n_steps), 0.0)
    p = np.where(passes.by_uav, uav_p(passes.alt_agl_m), searcher_p)
    log_miss = np.log1p(-np.minimum(p, _P_CEILING))
    order = np.lexsort((~passes.by_uav, passes.step, passes.person))
    person, lq = passes.person[order], log_miss[order]
    total = np.cumsum(lq)
    first = np.flatnonzero(np.r_[True, person[1:] != person[:-1]])
    offset = np.repeat(total[first] - lq[first], np.diff(np.r_[first, len(person)]))
    after = total - offset
    drop = np.exp(after - lq) - np.exp(after)
    per_step = np.bincount(passes.step[order], weights=drop, minlength=n_steps)[:n_steps] / n_people
    by_uav = float(drop[passes.by_uav[order]].sum()) / n_people
    return Found(np.cumsum(per_step), by_uav)
