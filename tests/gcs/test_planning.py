"""The planning seam: ``plan_scenario`` plans with exactly what it is given, and its types stay light."""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

import gcs.config.load
from gcs.config.load import DEFAULT_SCENARIO, AppConfig, load_config
from gcs.outputs.plan_geojson import plan_document
from gcs.planning.run import plan_scenario
from gcs.planning.types import METHODS, PlanningInputs, PlanRequest
from gcs.planning.world import planning_inputs
from planner.baselines import BASELINES
from planner.patterns import PATTERNS

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def app() -> AppConfig:
    return load_config(DEFAULT_SCENARIO)


@pytest.fixture(scope="module")
def inputs(app: AppConfig) -> PlanningInputs:
    few = replace(app.scenario, lost_person=replace(app.scenario.lost_person, walkers=200))
    return planning_inputs(few)


def test_the_method_list_is_the_planners() -> None:
    assert METHODS == ("risk", "pos", *BASELINES, *(p for p in PATTERNS if p not in BASELINES))


def test_plan_scenario_plans_with_the_parameters_it_is_given(
    app: AppConfig, inputs: PlanningInputs, monkeypatch: pytest.MonkeyPatch
) -> None:
    def no_files(*_args: object) -> None:
        raise AssertionError("plan_scenario read a configuration file")

    monkeypatch.setattr(gcs.config.load, "_read_toml", no_files)
    params = replace(app.planner, risk=replace(app.planner.risk, kind="paper"))
    request = PlanRequest(uav_ids=("uav2",), budget_m=1500.0, seed=5, time_limit_s=2.5, method="no_uav")
    outcome = plan_scenario(inputs, request, params)
    assert outcome.risk_kind == "paper" and outcome.context.params.adam.time_budget_s == 2.5
    assert params.adam.time_budget_s == app.planner.adam.time_budget_s  # the given parameters are not changed
    (uav,) = outcome.scenario.uav_team.uavs
    assert (uav.uav_id, uav.path_length_budget_m) == ("uav2", 1500.0) and outcome.uav_ids == ()
    assert outcome.seed == 5 and outcome.result.method == "no_uav" and outcome.planning_time_s > 0
    props = plan_document(outcome)["properties"]
    assert (props["risk_kind"], props["seed"], props["method"]) == ("paper", 5, "no_uav")
    assert props["planning_time_s"] == outcome.planning_time_s and props["risk"] == outcome.result.risk


def test_the_seam_loads_without_the_planner() -> None:
    """Decoding requests and assembling incidents must not wait for torch (the daemon loads it in the
    background)."""
    code = (
        "import sys, gcs.planning.types, gcs.planning.world, gcs.service.daemon, gcs.outputs.plan_geojson; "
        "print(sorted(m for m in ('torch', 'gcs.planning.run', 'planner.context') if m in sys.modules))"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=60, check=True
    )
    assert done.stdout.strip() == "[]"


def test_a_requested_budget_never_outlasts_the_air_time(inputs: PlanningInputs) -> None:
    from gcs.planning.run import select_uavs
    from planner.sortie import with_sortie_budgets

    uavs = tuple(replace(u, endurance_s=300.0) for u in inputs.scenario.uav_team.uavs)
    short = with_sortie_budgets(replace(inputs.scenario, uav_team=replace(inputs.scenario.uav_team, uavs=uavs)))
    allowed = {u.uav_id: u.path_length_budget_m for u in short.uav_team.uavs}
    assert all(b < 2000.0 for b in allowed.values())  # 240 s of air time: less than the configured 2000 m
    longer = select_uavs(short, PlanRequest(budget_m=5000.0))
    assert {u.uav_id: u.path_length_budget_m for u in longer.uav_team.uavs} == allowed
    shorter = select_uavs(short, PlanRequest(uav_ids=("uav1",), budget_m=900.0))
    assert [(u.uav_id, u.path_length_budget_m) for u in shorter.uav_team.uavs] == [("uav1", 900.0)]
