"""The incident's belief, updated by what happened: ``status``'s ``belief`` and ``sar/<incident>/belief``.

Incident time: the LKP's ``time_utc`` is t = 0; the search starts ``search_start_s`` later (the LKP's, else
``[scenario] search_start_s``) and ends ``[scenario] search_duration_s`` after that. A plan or belief time
(``at_utc``) must lie within the search; the default (now) is clamped into it. Without ``time_utc`` the incident
has no clock: no belief, and plans as before (from the search start, on the prior).

The belief at ``at_s``: the planning lost-person model's walkers (the incident's model and ``[lost_person]
seed``, simulated over the incident's terrain) reweighted by :func:`planner.belief_update.observed_belief`:
every stored track's vertices up to ``at_s`` (each with its own detection: a searcher's ``radius_m`` and ``p``,
a UAV's ``camera_fov_deg``, the rest of ``[evaluation]``'s detection model; a UAV's height above the terrain is
its ``alt_amsl_m`` less the DEM, and a vertex without altitude flies at the middle of ``[uav]``'s altitude band)
and every clue up to ``at_s`` (a clue before the LKP counts at the LKP). Computing it is blocking (seconds):
the daemon runs it in a worker thread and keeps the last result per incident for ``status``.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gcs.geo.geodetic import LocalFrame
from gcs.geo.geotiff import grid_geotiff_bytes
from gcs.planning.world import make_lost_person_model
from gcs.service.incident import Assembler, Assembly, IncidentState
from gcs.service.intake import LkpInput, sector_in_frame
from gcs.service.protocol import Code, ServiceError
from gcs.service.times import format_utc
from gcs.service.tracks import ClueInput, TrackInput
from planner.belief_update import Belief, Clue, Observed, Searched, belief_grid, observed_belief, particle_positions
from planner.evaluate import DetectionParams
from planner.geometry import points_in_polygon
from planner.grid import GridSpec
from planner.lost_person import WalkerTracks, snapshot_times_s
from planner.plan import TimedTrack
from planner.scenario import SearchTiming

FloatArray = NDArray[np.float64]
OUTSIDE_TAG = "SAR_OUTSIDE_MASS"  # GeoTIFF tag of the belief's mass outside the grid (docs/api.md)
MAX_CACHED = 16  # beliefs kept (of the current revisions; others are dropped)
WALKER_HORIZON_STEP_S = 1800.0  # walkers are simulated to the search end, or in steps of this beyond it


# --- incident time ------------------------------------------------------------------------------------------------
def search_window_s(lkp: LkpInput, base: SearchTiming) -> tuple[float, float]:
    """``(start, end)`` of the search, seconds since the LKP."""
    start = base.search_start_s if lkp.search_start_s is None else lkp.search_start_s
    return start, start + base.search_duration_s


def plan_time_s(
    lkp: LkpInput | None, base: SearchTiming, at_us: int | None, now_us: int, field: str = "at_utc"
) -> float | None:
    """The plan (or belief) time, seconds since the LKP: ``at_us`` (refused outside the search, naming
    ``field``), else ``now_us`` clamped into the search; ``None`` when the LKP has no ``time_utc`` (then a given
    ``at_us`` is refused)."""
    if lkp is None or lkp.time_us is None:
        if at_us is not None:
            raise ServiceError(
                Code.INVALID_REQUEST, "needs the LKP's properties.time_utc (the incident's clock)", field
            )
        return None
    start_s, end_s = search_window_s(lkp, base)
    if at_us is None:
        return min(max((now_us - lkp.time_us) / 1e6, start_s), end_s)
    at_s = (at_us - lkp.time_us) / 1e6
    start_utc = format_utc(lkp.time_us + round(start_s * 1e6))
    if at_s < start_s:
        raise ServiceError(Code.INVALID_REQUEST, f"{format_utc(at_us)} is before the search start ({start_utc})", field)
    if at_s > end_s:
        end_utc = format_utc(lkp.time_us + round(end_s * 1e6))
        raise ServiceError(Code.INVALID_REQUEST, f"{format_utc(at_us)} is after the search end ({end_utc})", field)
    return at_s


def utc_of(lkp: LkpInput, t_s: float) -> str:
    assert lkp.time_us is not None
    return format_utc(lkp.time_us + round(t_s * 1e6))


# --- what happened, in the planner's terms --------------------------------------------------------------------------
def observed(state: IncidentState, assembly: Assembly, at_s: float, detection: DetectionParams) -> Observed:
    """The incident's tracks and clues up to ``at_s`` (since the LKP) in the assembly's frame."""
    lkp = state.lkp
    assert lkp is not None and lkp.time_us is not None
    scenario = assembly.inputs.scenario
    start_s = scenario.timing.search_start_s
    team = scenario.uav_team
    default_alt_m = 0.5 * (team.alt_min_agl_m + team.alt_max_agl_m)
    groups: dict[tuple[str, tuple[tuple[str, float], ...]], list[TimedTrack]] = {}
    for _, track in sorted(state.tracks.items()):
        timed = _timed(track, assembly, lkp.time_us, start_s, default_alt_m)
        if timed is not None:
            groups.setdefault((track.kind, tuple(sorted(track.detection.items()))), []).append(timed)
    searched = tuple(
        _searched(kind, dict(det), tracks, detection, at_s - start_s) for (kind, det), tracks in groups.items()
    )
    clues = tuple(_clue(c, assembly.frame, lkp.time_us) for _, c in sorted(state.clues.items()))
    grid = scenario.grid
    return Observed(at_s, searched, tuple(c for c in clues if c.time_s <= at_s), grid.n_cells * grid.cell_area_m2)


def _timed(
    track: TrackInput, assembly: Assembly, lkp_us: int, start_s: float, default_alt_m: float
) -> TimedTrack | None:
    v = track.vertices
    xy = assembly.frame.to_enu_m([p[1] for p in v], [p[2] for p in v])
    times_s = np.array([(p[0] - lkp_us) / 1e6 - start_s for p in v])
    if track.kind == "searcher":
        alt = np.zeros(len(v))
    else:
        ground = assembly.inputs.scenario.terrain.elevation_at(xy)
        amsl = np.array([math.nan if p[3] is None else p[3] for p in v])
        alt = np.where(np.isnan(amsl), default_alt_m, np.maximum(amsl - ground, 0.0))
    if len(v) < 2:
        return None  # one vertex sweeps nothing
    return TimedTrack(times_s, xy, alt)


def _searched(
    kind: str, det: dict[str, float], tracks: list[TimedTrack], base: DetectionParams, until_s: float
) -> Searched:
    if kind == "searcher":
        detection = replace(base, searcher_radius_m=det["radius_m"], searcher_p=det["p"])
        return Searched((), tuple(tracks), detection, until_s)
    return Searched(tuple(tracks), (), replace(base, camera_fov_deg=det["camera_fov_deg"]), until_s)


def _clue(c: ClueInput, frame: LocalFrame, lkp_us: int) -> Clue:
    xy = frame.to_enu_m(c.lonlat[0], c.lonlat[1])[0]
    return Clue(np.asarray(xy, dtype=np.float64), max((c.time_us - lkp_us) / 1e6, 0.0), c.confidence, c.sigma_m)


# --- the belief ---------------------------------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class BeliefResult:
    """The belief at ``at_utc``: ``cells (n_y, n_x)`` probability per cell of ``grid`` and ``outside`` (their
    sum is 1), ``pos_so_far``, ``poa`` per active sector and ``rest`` (in no sector)."""

    revision: int
    at_s: float
    at_utc: str
    grid: GridSpec
    frame: LocalFrame
    cells: FloatArray
    outside: float
    pos_so_far: float
    poa: Mapping[str, float]
    rest: float

    def summary(self) -> dict[str, Any]:
        """``status``'s ``belief``."""
        return {
            "at_utc": self.at_utc,
            "revision": self.revision,
            "pos_so_far": self.pos_so_far,
            "poa": dict(self.poa),
            "outside": self.rest,
            "outside_grid": self.outside,
        }

    def vector(self) -> FloatArray:
        """The grid with the outside mass appended (what :func:`planner.belief_update.total_variation` compares)."""
        return np.append(self.cells.ravel(), self.outside)

    def geotiff(self) -> bytes:
        tags = {OUTSIDE_TAG: repr(self.outside), "SAR_AT_UTC": self.at_utc, "SAR_POS_SO_FAR": repr(self.pos_so_far)}
        return grid_geotiff_bytes(self.grid, self.frame, self.cells, "probability of the lost person per cell", tags)


class BeliefService:
    """Computes beliefs (blocking, thread-safe) and caches them by (inputs revision, time), and the walkers by
    what they depend on (LKP, terrain, grid, horizon)."""

    def __init__(self, assembler: Assembler, detection: DetectionParams) -> None:
        self.assembler = assembler
        self.detection = detection
        self._lock = threading.Lock()
        self._walkers: dict[str, tuple[Any, WalkerTracks]] = {}
        self._results: dict[tuple[str, int, float], BeliefResult] = {}

    def compute(self, state: IncidentState, at_s: float) -> BeliefResult:
        key = (state.incident, state.revision, round(at_s, 3))
        with self._lock:
            cached = self._results.get(key)
        if cached is not None:
            return cached
        assembly = self.assembler.assemble(state)
        seen = observed(state, assembly, at_s, self.detection)
        walkers = self.walkers(state, assembly, at_s)
        belief = observed_belief(walkers, seen, assembly.inputs.scenario.timing.search_start_s)
        result = self._result(state, assembly, belief, at_s)
        with self._lock:
            kept = [(k, v) for k, v in self._results.items() if k[0] != state.incident or k[1] == state.revision]
            self._results = dict(kept[-(MAX_CACHED - 1) :])
            self._results[key] = result
        return result

    def walkers(self, state: IncidentState, assembly: Assembly, at_s: float) -> WalkerTracks:
        """The planning model's walkers (its seed) to the search end, or past ``at_s`` in steps."""
        inputs = assembly.inputs
        s, lp = inputs.scenario, inputs.lost_person
        end_s = s.timing.search_end_s
        horizon_s = end_s if at_s <= end_s else math.ceil(at_s / WALKER_HORIZON_STEP_S) * WALKER_HORIZON_STEP_S
        key = (state.lkp, state.tiles_revision, s.grid, s.origin, lp, horizon_s)
        with self._lock:
            held = self._walkers.get(state.incident)
        if held is not None and held[0] == key:
            return held[1]
        times = snapshot_times_s(horizon_s, lp.snapshot_interval_s)
        rng = np.random.default_rng(lp.seed)
        walkers = make_lost_person_model(lp).simulate(s.terrain, s.lkp_enu_m, lp.walkers, times, rng)
        with self._lock:
            self._walkers[state.incident] = (key, walkers)
        return walkers

    def _result(self, state: IncidentState, assembly: Assembly, belief: Belief, at_s: float) -> BeliefResult:
        assert state.lkp is not None
        grid = assembly.inputs.scenario.grid
        cells, outside = belief_grid(belief, grid, at_s)
        xy = particle_positions(belief, at_s)
        poa: dict[str, float] = {}
        anywhere = np.zeros(len(xy), dtype=bool)
        for sector in state.active_sectors():
            inside = points_in_polygon(xy, sector_in_frame(sector, assembly.frame).polygon_enu_m)
            poa[sector.sector_id] = float(belief.weights[inside].sum())
            anywhere |= inside
        return BeliefResult(
            state.revision, at_s, utc_of(state.lkp, at_s), grid, assembly.frame, cells, outside,
            belief.pos_so_far, poa, float(belief.weights[~anywhere].sum()),
        )  # fmt: skip
