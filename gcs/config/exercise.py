"""The ``[exercise]`` section: a whole incident simulated sortie after sortie (``sar-gcs bench exercise``).

The UAVs fly one sortie after another (a battery swap of ``turnaround_s`` between landing and the next launch)
while simulated ground teams walk their sectors as they really do (one of ``searchers`` per incident, cycled:
``anticipated`` or an ``[evaluation.searchers.NAME]`` deviation). Each sortie is planned with the
``planner_*`` settings (lighter than ``[planner]``: an exercise plans many sorties). The planner never reads
the people or the deviations.
"""

from __future__ import annotations

from dataclasses import dataclass

from gcs.config.evaluation import ANTICIPATED, EvaluationConfig
from gcs.config.reader import TableReader, non_negative, positive
from gcs.errors import ConfigError


@dataclass(frozen=True, slots=True)
class ExerciseConfig:
    """How ``bench exercise`` runs an incident (see the module docstring)."""

    turnaround_s: float
    max_sorties: int
    searchers: tuple[str, ...]
    planner_time_budget_s: float
    planner_particles: int
    planner_seed_time_budget_s: float
    pattern_altitudes_m: tuple[float, ...]
    pattern_aspects: tuple[float, ...]


def parse_exercise(x: TableReader, evaluation: EvaluationConfig) -> ExerciseConfig:
    searchers = x.strings("searchers")
    if not searchers:
        raise ConfigError(x.key("searchers"), "needs at least one entry")
    for name in searchers:
        if name != ANTICIPATED and name not in evaluation.searcher_deviations:
            known = [ANTICIPATED, *sorted(evaluation.searcher_deviations)]
            raise ConfigError(x.key("searchers"), f"unknown searchers {name!r}; known: {known}")
    return ExerciseConfig(
        turnaround_s=x.number("turnaround_s", "s", non_negative, ">= 0"),
        max_sorties=x.integer("max_sorties", 1),
        searchers=searchers,
        planner_time_budget_s=x.number("planner_time_budget_s", "s", positive, "> 0"),
        planner_particles=x.integer("planner_particles", 1),
        planner_seed_time_budget_s=x.number("planner_seed_time_budget_s", "s", positive, "> 0"),
        pattern_altitudes_m=_non_empty(x, "pattern_altitudes_m", "m"),
        pattern_aspects=_non_empty(x, "pattern_aspects", ""),
    )


def _non_empty(x: TableReader, name: str, unit: str) -> tuple[float, ...]:
    values = x.numbers(name, unit)
    if not values or any(v <= 0 for v in values):
        raise ConfigError(x.key(name), f"needs at least one value, each > 0 {unit}, got {list(values)}")
    return values
