"""The ``[evaluation]`` section: how plans are judged (``sar-gcs bench paper``).

The headline judgement uses people from ``lost_person_model``, the detection curve of the ``[evaluation]`` keys
(the one the planner's sensor model is calibrated to) and the searchers as anticipated. The robustness
combinations (``[evaluation.robustness]``) judge the same plans on other people (``[evaluation.agent_alt]``,
the other planning-free model), an uncalibrated detection curve (``[evaluation.detection_uncalibrated]``) and
searchers who deviate from their tracks (``[evaluation.searchers.NAME]``). None of it reaches the planner.
"""

from __future__ import annotations

from dataclasses import dataclass

from gcs.config.reader import TableReader, non_negative, positive
from gcs.config.scenario import ScenarioConfig
from gcs.errors import ConfigError
from planner.evaluate import UAV_CURVES, DetectionParams
from planner.lost_person.agent import AgentParams
from planner.searcher import SECTOR_ORDERS, SearcherDeviation

PEOPLE_MODELS = ("agent", "agent_alt", "ring", "dynamic", "other")
DETECTIONS = ("calibrated", "uncalibrated")
ANTICIPATED = "anticipated"
# planner.pattern_fit.DATUMS, spelled out so that loading the configuration does not load torch (a test keeps
# them equal)
DATUMS = ("lkp", "centroid")


@dataclass(frozen=True, slots=True)
class RobustnessSets:
    """The combinations bench paper judges every plan under: each of ``people`` x ``detection`` x
    ``searchers`` (people: concrete model names, ``other`` already resolved)."""

    people: tuple[str, ...]
    detection: tuple[str, ...]
    searchers: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class PatternSweep:
    """The variants of every classic pattern bench paper flies (``[evaluation.patterns]``)."""

    altitudes_m: tuple[float, ...]
    datums: tuple[str, ...]
    aspects: tuple[float, ...]
    star_sets: tuple[int, ...]


@dataclass(frozen=True, slots=True)
class EvaluationConfig:
    """How plans are judged: which lost-person model simulates the people, how many, detection; the
    evaluation-only alternatives of the robustness combinations; and the upper bound on any plan (people drawn
    for its allocation, its cell side)."""

    lost_person_model: str
    people: int
    seed: int
    detection: DetectionParams
    agent: AgentParams
    agent_alt: AgentParams
    detection_uncalibrated: DetectionParams
    searcher_deviations: dict[str, SearcherDeviation]
    robustness: RobustnessSets
    patterns: PatternSweep
    bound_people: int
    bound_cell_m: float

    def detection_named(self, name: str) -> DetectionParams:
        return self.detection if name == "calibrated" else self.detection_uncalibrated


def parse_evaluation(e: TableReader, scenario: ScenarioConfig) -> EvaluationConfig:
    model = e.text("lost_person_model", ("agent", "ring", "dynamic"))
    _check_people_model(e, "lost_person_model", model, scenario)
    fov = scenario.uav_team.camera_fov_deg
    with e.building():
        detection = DetectionParams(
            camera_fov_deg=fov,
            uav_p_max=e.number("uav_p_max", "(probability)"),
            uav_half_alt_m=e.number("uav_half_alt_m", "m", positive, "> 0"),
            searcher_radius_m=e.number("searcher_radius_m", "m", positive, "> 0"),
            searcher_p=e.number("searcher_p", "(probability)"),
            time_step_s=e.number("time_step_s", "s", positive, "> 0"),
            uav_curve=e.text("uav_curve", UAV_CURVES),
            uav_logistic_width_m=e.number("uav_logistic_width_m", "m", positive, "> 0"),
        )
    deviations = e.table("searchers")
    return EvaluationConfig(
        lost_person_model=model,
        people=e.integer("people", 1),
        seed=e.integer("seed"),
        detection=detection,
        agent=parse_agent(e.table("agent")),
        agent_alt=parse_agent(e.table("agent_alt")),
        detection_uncalibrated=_uncalibrated(e.table("detection_uncalibrated"), detection),
        searcher_deviations={name: parse_deviation(deviations.table(name)) for name in sorted(deviations.data)},
        robustness=_robustness(e.table("robustness"), scenario, set(deviations.data)),
        patterns=_patterns(e.table("patterns")),
        bound_people=e.integer("bound_people", 1),
        bound_cell_m=e.number("bound_cell_m", "m", positive, "> 0"),
    )


def _check_people_model(e: TableReader, key: str, model: str, scenario: ScenarioConfig) -> None:
    if model == scenario.lost_person.model:
        raise ConfigError(
            e.key(key),
            f"must differ from lost_person.model ({model!r}): plans are judged on people they were not planned for",
        )
    if model == "ring" and scenario.lost_person.ring is None:
        raise ConfigError(e.key(key), "'ring' needs lost_person.ring.distance_quantiles_km")


def parse_agent(a: TableReader) -> AgentParams:
    """One parameter set of the agent-based lost-person model."""
    with a.building():
        return AgentParams(
            weights=a.numbers("weights", "(probability)"),
            step_m=a.number("step_m", "m", positive, "> 0"),
            step_s=a.number("step_s", "s", positive, "> 0"),
            hold_steps=a.integer("hold_steps", 1),
            mobile_time_scale_s=a.number("mobile_time_scale_s", "s", positive, "> 0"),
            mobile_time_shape=a.number("mobile_time_shape", "(dimensionless)", positive, "> 0"),
        )


def _uncalibrated(d: TableReader, calibrated: DetectionParams) -> DetectionParams:
    """The UAV curve the planner was not calibrated to; the searchers' detection is the calibrated one's."""
    with d.building():
        return DetectionParams(
            camera_fov_deg=calibrated.camera_fov_deg,
            uav_p_max=d.number("uav_p_max", "(probability)", lambda p: 0 < p <= 1, "in (0, 1]"),
            uav_half_alt_m=d.number("uav_half_alt_m", "m", positive, "> 0"),
            searcher_radius_m=calibrated.searcher_radius_m,
            searcher_p=calibrated.searcher_p,
            time_step_s=calibrated.time_step_s,
            uav_curve=d.text("uav_curve", UAV_CURVES),
            uav_logistic_width_m=d.number("uav_logistic_width_m", "m", positive, "> 0"),
        )


def parse_deviation(s: TableReader) -> SearcherDeviation:
    """One way the searchers deviate from their anticipated tracks."""
    with s.building():
        return SearcherDeviation(
            start_delay_s=s.number("start_delay_s", "s", non_negative, ">= 0"),
            speed_factor=s.number("speed_factor", "(dimensionless)", positive, "> 0"),
            sector_order=s.text("sector_order", SECTOR_ORDERS),
        )


def _robustness(r: TableReader, scenario: ScenarioConfig, deviations: set[str]) -> RobustnessSets:
    people = []
    for name in r.strings("people"):
        if name not in PEOPLE_MODELS:
            raise ConfigError(r.key("people"), f"entries must be in {list(PEOPLE_MODELS)}, got {name!r}")
        resolved = _other_model(scenario) if name == "other" else name
        if resolved is None:
            continue  # no third model in this scenario (ring needs its distance quantiles)
        if resolved in ("ring", "dynamic"):
            _check_people_model(r, "people", resolved, scenario)
        people.append(resolved)
    detection = r.strings("detection")
    bad = [d for d in detection if d not in DETECTIONS]
    if bad:
        raise ConfigError(r.key("detection"), f"entries must be in {list(DETECTIONS)}, got {bad[0]!r}")
    searchers = r.strings("searchers")
    unknown = [s for s in searchers if s != ANTICIPATED and s not in deviations]
    if unknown:
        raise ConfigError(
            r.key("searchers"), f"{unknown[0]!r} is neither {ANTICIPATED!r} nor an [evaluation.searchers] table"
        )
    return RobustnessSets(tuple(dict.fromkeys(people)), tuple(dict.fromkeys(detection)), tuple(searchers))


def _other_model(scenario: ScenarioConfig) -> str | None:
    """The planning-free model that is neither the agent model nor the planner's, if the scenario has it."""
    if scenario.lost_person.model == "ring":
        return "dynamic"
    return "ring" if scenario.lost_person.ring is not None else None


def _patterns(p: TableReader) -> PatternSweep:
    datums = p.strings("datums")
    if not datums or any(d not in DATUMS for d in datums):
        raise ConfigError(p.key("datums"), f"must be a non-empty list of {list(DATUMS)}, got {list(datums)!r}")
    star_sets = p.numbers("star_sets", "(count)")
    if not star_sets or any(k < 1 or k != int(k) for k in star_sets):
        raise ConfigError(p.key("star_sets"), f"must be a non-empty list of integers >= 1, got {list(star_sets)!r}")
    altitudes = _positive_list(p, "altitudes_m", "m")
    aspects = _positive_list(p, "aspects", "(lane length / box width)")
    return PatternSweep(altitudes, datums, aspects, tuple(int(k) for k in star_sets))


def _positive_list(p: TableReader, name: str, unit: str) -> tuple[float, ...]:
    values = p.numbers(name, unit)
    if not values or any(v <= 0 for v in values):
        raise ConfigError(p.key(name), f"must be a non-empty list of numbers > 0 {unit}, got {list(values)!r}")
    return values
