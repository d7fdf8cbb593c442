"""``sar-gcs mock-fleet --config FILE``: mock PX4/ArduPilot autopilots for the ``[[fleet]]`` of a config.

One mock per fleet vehicle, with its system id and autopilot, reachable the way the fleet entry says
(``udpin://H:P``: the GCS listens on P, so the mock sends there; ``udpout://H:P``: the GCS sends to P,
so the mock listens there). ``[mock_fleet]`` sets capacities, home, flight time scale and per-vehicle
faults; the mocks parse it themselves (:mod:`sitl_mocks.config`). Runs until Ctrl-C (or ``--duration-s``),
printing what the vehicles receive and do.
"""

from __future__ import annotations

import argparse
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from gcs.config.fleet import VehicleConfig
from gcs.config.load import load_config
from gcs.errors import ConfigError
from sitl_mocks.config import FleetVehicle, MockConfigError, MockFleet, parse_mock_fleet
from sitl_mocks.runner import MockRunner


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("mock-fleet", help="run mock PX4/ArduPilot autopilots for the [[fleet]] of a config")
    p.add_argument("--config", type=Path, action="append", required=True, help="config file(s), merged in order")
    p.add_argument("--duration-s", type=float, default=0.0, help="stop after this long (default: run until Ctrl-C)")
    p.set_defaults(run=run)


def mock_fleet_for(table: Mapping[str, Any], fleet: Sequence[VehicleConfig]) -> MockFleet:
    """One mock per ``fleet`` vehicle, as the mocks parse the ``[mock_fleet]`` table (``AppConfig.mock_fleet``);
    a bad value is a ``ConfigError`` naming the same dotted key."""
    vehicles = [FleetVehicle(v.uav_id, v.system_id, v.autopilot, v.connection_url, v.speed_m_s) for v in fleet]
    try:
        return parse_mock_fleet(table, vehicles)
    except MockConfigError as err:
        raise ConfigError(err.key, err.detail) from None


def run(args: argparse.Namespace) -> int:
    cfg = load_config(*args.config)
    if not cfg.fleet:
        raise ConfigError("fleet", "no [[fleet]] vehicles to mock")
    specs = mock_fleet_for(cfg.mock_fleet, cfg.fleet).vehicles
    lock = threading.Lock()

    def show(text: str) -> None:  # called on the mock thread
        with lock:
            print(f"{time.strftime('%H:%M:%S')} {text}", flush=True)

    with MockRunner(specs, on_event=show) as runner:
        for spec, link in specs:
            target = f"sending to {link.gcs_host}:{link.gcs_port}" if link.gcs_port else "waiting for the GCS"
            show(
                f"{spec.label}: {spec.flavour} system id {spec.system_id} on udp port {runner.port(spec.system_id)}, "
                f"{target}{'; faults: ' + str(spec.faults) if spec.faults != type(spec.faults)() else ''}"
            )
        _wait(args.duration_s)
        for spec, _ in specs:
            counts = runner.inspect(spec.system_id, lambda v: [v.store.count(t) for t in (0, 1, 2)])
            show(f"{spec.label}: holds mission {counts[0]}, fence {counts[1]}, rally {counts[2]} items")
    return 0


def _wait(duration_s: float) -> None:
    """Sleep until ``duration_s`` has passed (forever when 0); Ctrl-C ends it."""
    end = time.monotonic() + duration_s if duration_s > 0 else None
    try:
        while end is None or time.monotonic() < end:
            time.sleep(0.2 if end is None else max(0.0, min(0.2, end - time.monotonic())))
    except KeyboardInterrupt:
        print("stopping the mock fleet", flush=True)
