"""The classic search patterns a UAV pilot would fly, as team planners: the baselines the product must beat.

Every pattern is flown by the whole team (the ground split between the UAVs), each UAV from its start
through its share of the pattern to its end, level at one altitude AGL (clipped to the team's band), with
lanes or passes one camera swath ``S = 2 h tan(fov / 2)`` apart, sized so the flown curve uses the UAV's
budget (the largest pattern that fits, :func:`planner.pattern_fit.fit_route`), detoured around no-fly
zones, fitted to Bezier chains and checked by :func:`planner.pipeline.finish` like every other plan.

* ``parallel_track``: a box of lanes centred on the datum, one contiguous strip per UAV
  (:func:`planner.pattern_lanes.plan_parallel_track`).
* ``expanding_square``: square spirals from the datum, one per UAV, interleaved
  (:func:`planner.pattern_radial.plan_expanding_square`).
* ``sector_search``: IAMSAR three-triangle stars through the datum, one per UAV, rotated apart
  (:func:`planner.pattern_radial.plan_sector_search`).
* ``lawnmower``: each UAV surveys its own sector, or its own strip of the area when there are more UAVs
  than sectors (:func:`planner.pattern_lanes.plan_sector_lawnmower`).

The datum is the LKP or the centroid of the planning heatmap (:func:`planner.pattern_fit.datum_enu_m`).
:func:`sweep_pattern` flies one pattern over several altitudes and shapes, for a benchmark to keep the best
in hindsight, as a fair comparison with the planner requires.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from planner.context import PlanningContext
from planner.errors import require
from planner.pattern_fit import DATUMS, pattern_altitude_m
from planner.pattern_lanes import plan_parallel_track, plan_sector_lawnmower
from planner.pattern_radial import plan_expanding_square, plan_sector_search
from planner.plan import PlanResult

PATTERNS = ("parallel_track", "expanding_square", "sector_search", "lawnmower")
DATUM_PATTERNS = ("parallel_track", "expanding_square", "sector_search")
SWEEP_ALTITUDES_M = (40.0, 60.0, 80.0, 100.0)
SWEEP_ASPECTS = (0.5, 1.0, 2.0)
SWEEP_STAR_SETS = (1, 2, 3)


@dataclass(frozen=True, slots=True)
class PatternVariant:
    """One way to fly a pattern.

    name: one of ``PATTERNS``; alt_agl_m: altitude AGL (clipped to the band when flown);
    datum: ``"lkp"`` or ``"centroid"`` (datum patterns only); aspect: parallel track's lane length over
    box width when the lanes per UAV are chosen; star_sets: sector search stars per UAV.
    """

    name: str
    alt_agl_m: float
    datum: str = "lkp"
    aspect: float = 1.0
    star_sets: int = 1

    def __post_init__(self) -> None:
        require(self.name in PATTERNS, "pattern", f"must be one of {list(PATTERNS)}, got {self.name!r}")
        require(self.datum in DATUMS, "pattern.datum", f"must be one of {list(DATUMS)}, got {self.datum!r}")
        require(self.aspect > 0, "pattern.aspect", f"must be > 0, got {self.aspect}")
        require(self.star_sets >= 1, "pattern.star_sets", f"must be >= 1, got {self.star_sets}")


def plan_variant(
    ctx: PlanningContext,
    variant: PatternVariant,
    rng: np.random.Generator,
    lengths_m: Mapping[str, float] | None = None,
) -> PlanResult:
    """Fly ``variant`` with the team; ``lengths_m`` (per ``uav_id``) flies less than the budgets."""
    v = variant
    if v.name == "parallel_track":
        return plan_parallel_track(ctx, v.alt_agl_m, rng, v.datum, aspect=v.aspect, lengths_m=lengths_m)
    if v.name == "expanding_square":
        return plan_expanding_square(ctx, v.alt_agl_m, rng, v.datum, lengths_m=lengths_m)
    if v.name == "sector_search":
        return plan_sector_search(ctx, v.alt_agl_m, rng, v.datum, v.star_sets, lengths_m=lengths_m)
    return plan_sector_lawnmower(ctx, v.alt_agl_m, rng, lengths_m)


def plan_pattern(
    ctx: PlanningContext,
    name: str,
    alt_agl_m: float,
    rng: np.random.Generator,
    datum: str = "lkp",
    lengths_m: Mapping[str, float] | None = None,
) -> PlanResult:
    """Pattern ``name`` (one of ``PATTERNS``) at ``alt_agl_m`` AGL from ``datum``, default shape."""
    return plan_variant(ctx, PatternVariant(name, alt_agl_m, datum), rng, lengths_m)


def pattern_variants(
    ctx: PlanningContext,
    name: str,
    altitudes_m: Sequence[float] = SWEEP_ALTITUDES_M,
    datums: Sequence[str] = DATUMS,
    aspects: Sequence[float] = SWEEP_ASPECTS,
    star_sets: Sequence[int] = SWEEP_STAR_SETS,
) -> list[PatternVariant]:
    """The distinct variants of ``name``: altitudes clipped to the band (duplicates dropped), datums for
    the datum patterns, aspects for parallel track, star sets for sector search."""
    alts = sorted({pattern_altitude_m(ctx, a) for a in altitudes_m})
    ds = tuple(dict.fromkeys(datums)) if name in DATUM_PATTERNS else ("lkp",)
    shapes: list[tuple[float, int]] = [(1.0, 1)]
    if name == "parallel_track":
        shapes = [(a, 1) for a in dict.fromkeys(aspects)]
    elif name == "sector_search":
        shapes = [(1.0, k) for k in dict.fromkeys(star_sets)]
    return [PatternVariant(name, h, d, a, k) for h in alts for d in ds for a, k in shapes]


def sweep_pattern(
    ctx: PlanningContext,
    name: str,
    rng: np.random.Generator,
    altitudes_m: Sequence[float] = SWEEP_ALTITUDES_M,
    datums: Sequence[str] = DATUMS,
    aspects: Sequence[float] = SWEEP_ASPECTS,
    star_sets: Sequence[int] = SWEEP_STAR_SETS,
    lengths_m: Mapping[str, float] | None = None,
) -> list[tuple[PatternVariant, PlanResult]]:
    """Every variant of ``name`` (:func:`pattern_variants`) flown, in order, with its plan; the caller
    scores them (risk, or its own evaluation) and keeps the best."""
    variants = pattern_variants(ctx, name, altitudes_m, datums, aspects, star_sets)
    return [(v, plan_variant(ctx, v, rng, lengths_m)) for v in variants]
