"""Fixtures shared by the service unit tests: the embedded paper scenario as daemon inputs."""

from __future__ import annotations

import pytest

from gcs.config.fleet import VehicleConfig
from gcs.config.load import DEFAULT_SCENARIO, AppConfig, load_config
from gcs.planning.world import build_scenario
from gcs.service.client import PutItem
from gcs.service.scenario_inputs import scenario_inputs

FLEET = (
    VehicleConfig("uav1", "udpin://127.0.0.1:14541", 1, "px4", 8.0, 1200.0),
    VehicleConfig("uav2", "udpin://127.0.0.1:14542", 2, "ardupilot", 8.0, 1200.0),
    VehicleConfig("uav3", "udpin://127.0.0.1:14543", 3, "ardupilot", 8.0, 1200.0),
)


@pytest.fixture(scope="session")
def paper_app() -> AppConfig:
    return load_config(DEFAULT_SCENARIO)


@pytest.fixture(scope="session")
def paper_items(paper_app: AppConfig) -> list[PutItem]:
    terrain = build_scenario(paper_app.scenario).terrain
    return scenario_inputs(paper_app.scenario, FLEET, terrain)
