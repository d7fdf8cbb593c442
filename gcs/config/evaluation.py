"""The ``[evaluation]`` section: how plans are judged (``sar-gcs bench paper``)."""

from __future__ import annotations

from dataclasses import dataclass

from gcs.config.reader import TableReader, positive
from gcs.config.scenario import ScenarioConfig
from gcs.errors import ConfigError
from planner.evaluate import DetectionParams
from planner.lost_person.agent import AgentParams


@dataclass(frozen=True, slots=True)
class EvaluationConfig:
    """How plans are judged: which lost-person model simulates the people, how many, detection."""

    lost_person_model: str
    people: int
    seed: int
    detection: DetectionParams
    agent: AgentParams


def parse_evaluation(e: TableReader, scenario: ScenarioConfig) -> EvaluationConfig:
    model = e.text("lost_person_model", ("agent", "ring", "dynamic"))
    if model == scenario.lost_person.model:
        raise ConfigError(
            e.key("lost_person_model"),
            f"must differ from lost_person.model ({model!r}): plans are judged on people they were not planned for",
        )
    if model == "ring" and scenario.lost_person.ring is None:
        raise ConfigError(e.key("lost_person_model"), "'ring' needs lost_person.ring.distance_quantiles_km")
    a = e.table("agent")
    with e.building():
        detection = DetectionParams(
            camera_fov_deg=scenario.uav_team.camera_fov_deg,
            uav_p_max=e.number("uav_p_max", "(probability)"),
            uav_half_alt_m=e.number("uav_half_alt_m", "m", positive, "> 0"),
            searcher_radius_m=e.number("searcher_radius_m", "m", positive, "> 0"),
            searcher_p=e.number("searcher_p", "(probability)"),
            time_step_s=e.number("time_step_s", "s", positive, "> 0"),
        )
    with a.building():
        agent = AgentParams(
            weights=a.numbers("weights", "(probability)"),
            step_m=a.number("step_m", "m", positive, "> 0"),
            step_s=a.number("step_s", "s", positive, "> 0"),
            hold_steps=a.integer("hold_steps", 1),
            mobile_time_scale_s=a.number("mobile_time_scale_s", "s", positive, "> 0"),
            mobile_time_shape=a.number("mobile_time_shape", "(dimensionless)", positive, "> 0"),
        )
    return EvaluationConfig(model, e.integer("people", 1), e.integer("seed"), detection, agent)
