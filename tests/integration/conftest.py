"""Real Zenoh sessions on loopback (multicast and gossip scouting off), real SQLite files, real GeoTIFF bytes."""

from __future__ import annotations

import json
import socket
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from gcs.config.fleet import VehicleConfig
from gcs.config.load import DEFAULT_SCENARIO, AppConfig, load_config
from gcs.planning.world import build_scenario
from gcs.service.client import Client, PutItem
from gcs.service.scenario_inputs import scenario_inputs
from sitl_mocks.runner import MockRunner
from sitl_mocks.spec import UdpLinkSpec, VehicleSpec
from tests.gcs.uplink_support import free_udp_port

FLEET = (
    VehicleConfig("uav1", "udpin://127.0.0.1:14541", 1, "px4", 8.0, 1200.0),
    VehicleConfig("uav2", "udpin://127.0.0.1:14542", 2, "ardupilot", 8.0, 1200.0),
    VehicleConfig("uav3", "udpin://127.0.0.1:14543", 3, "ardupilot", 8.0, 1200.0),
)
# Small enough for quick plans in tests: few walkers, a short search window.
FAST_SCENARIO = {
    "lost_person": {"walkers": 400},
    "scenario": {"search_duration_s": 1200.0},
    "planner": {"time_budget_s": 1.0},
}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def endpoint() -> str:
    return f"tcp/127.0.0.1:{free_port()}"


def daemon_app(
    data_dir: Path,
    incidents: tuple[str, ...],
    listen: str | None = None,
    connect: tuple[str, ...] = (),
    daemon_id: str = "d1",
    mode: str = "router",
    zenoh_config_file: str = "",
    more: dict[str, Any] | None = None,
    **service: Any,
) -> AppConfig:
    """A daemon configuration through the one loader (so every override is validated as a file would be)."""
    listen_eps = [listen] if listen else []
    client_eps = list(connect) if not listen else [listen]
    overrides: dict[str, Any] = {
        **FAST_SCENARIO,
        "service": {
            "daemon_id": daemon_id,
            "incidents": list(incidents),
            "data_dir": str(data_dir),
            "prepare_debounce_s": 0.05,
            **service,
        },
        "zenoh": {"mode": mode, "listen": listen_eps, "connect": list(connect), "config_file": zenoh_config_file},
        "client": {"connect": client_eps, "timeout_s": 20.0, "ack_timeout_s": 10.0},
        **(more or {}),
    }
    return load_config(DEFAULT_SCENARIO, overrides=overrides)


@pytest.fixture(scope="session")
def paper_items() -> list[PutItem]:
    """The embedded paper scenario as the inputs a command post would put (DEM tile first)."""
    app = load_config(DEFAULT_SCENARIO)
    return scenario_inputs(app.scenario, FLEET, build_scenario(app.scenario).terrain)


@pytest.fixture
def open_client() -> Iterator[Callable[..., Client]]:
    clients: list[Client] = []

    def make(app: AppConfig, incident: str, **kw: Any) -> Client:
        client = Client.open(app.client, incident, **kw)
        clients.append(client)
        client.wait_for_daemon(10.0)
        return client

    yield make
    for c in clients:
        c.close()


def wait_until(predicate: Callable[[], Any], timeout_s: float = 10.0, every_s: float = 0.05) -> Any:
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"condition not met within {timeout_s} s")
        time.sleep(every_s)


def planner_available() -> bool:
    try:
        import gcs.planning.run  # noqa: F401
    except ImportError:
        return False
    return True


needs_planner = pytest.mark.skipif(not planner_available(), reason="gcs.planning.run (the planner API) is missing")


CRAFT = (("uav1", 1, "px4"), ("uav2", 2, "ardupilot"), ("uav3", 3, "ardupilot"))
FAST_UPLINK = {"discovery_timeout_s": 3.0, "retry_delay_s": 0.1, "reconnect_timeout_s": 1.0}


@pytest.fixture(scope="module")
def mocks() -> Iterator[tuple[MockRunner, int]]:
    """One PX4 and two ArduPilot mocks sending to one ground-station UDP port."""
    port = free_udp_port()
    specs = [
        (
            VehicleSpec(
                sysid,
                flavour,
                name=uav_id,
                heartbeat_interval_s=0.25,
                home_lat_deg=37.1963,
                home_lon_deg=-80.5779,
                home_alt_amsl_m=600.0,
            ),
            UdpLinkSpec(gcs_port=port),
        )
        for uav_id, sysid, flavour in CRAFT
    ]
    with MockRunner(specs) as runner:
        yield runner, port


def registrations(items: list[PutItem], port: int, extra: tuple[str, ...] = ()) -> list[PutItem]:
    """The paper's fleet registrations pointed at the mocks' UDP port (plus vehicles nothing answers for)."""
    out = []
    for item in items:
        if item.kind == "fleet":
            reg = json.loads(item.payload)
            reg["connection_url"] = f"udpin://127.0.0.1:{port}"
            out.append(PutItem("fleet", item.item_id, json.dumps(reg).encode()))
        else:
            out.append(item)
    template = json.loads(next(i.payload for i in items if i.kind == "fleet"))
    for k, uav_id in enumerate(extra):
        out.append(
            PutItem(
                "fleet",
                uav_id,
                json.dumps({**template, "system_id": 10 + k, "connection_url": f"udpin://127.0.0.1:{port}"}).encode(),
            )
        )
    return out
