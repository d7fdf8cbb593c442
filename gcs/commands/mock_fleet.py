"""``sar-gcs mock-fleet --config FILE``: mock PX4/ArduPilot autopilots for the ``[[fleet]]`` of a config.

One mock per fleet vehicle, with its system id and autopilot, reachable the way the fleet entry says
(``udpin://H:P``: the GCS listens on P, so the mock sends there; ``udpout://H:P``: the GCS sends to P,
so the mock listens there). ``[mock_fleet]`` sets capacities, home, flight time scale and per-vehicle
faults. Runs until Ctrl-C (or ``--duration-s``), printing what the vehicles receive and do.
"""

from __future__ import annotations

import argparse
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from urllib.parse import urlsplit

from gcs.config.fleet import VehicleConfig
from gcs.config.load import load_config
from gcs.config.mock_fleet import MockFleetConfig
from gcs.errors import ConfigError
from sitl_mocks.runner import MockRunner
from sitl_mocks.spec import UdpLinkSpec, VehicleSpec

ANY_HOSTS = ("", "0.0.0.0")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("mock-fleet", help="run mock PX4/ArduPilot autopilots for the [[fleet]] of a config")
    p.add_argument("--config", type=Path, action="append", required=True, help="config file(s), merged in order")
    p.add_argument("--duration-s", type=float, default=0.0, help="stop after this long (default: run until Ctrl-C)")
    p.set_defaults(run=run)


def link_for(vehicle: VehicleConfig) -> UdpLinkSpec:
    """How the mock of ``vehicle`` must be reachable for the GCS's connection URL."""
    url = urlsplit(vehicle.connection_url)
    where = f"fleet[{vehicle.uav_id!r}].connection_url"
    try:
        port = url.port
    except ValueError:
        port = None
    if port is None or url.scheme not in ("udpin", "udp", "udpout"):
        raise ConfigError(where, f"mock vehicles need a udpin:// or udpout:// URL with a port, got {url.geturl()!r}")
    host = url.hostname or ""
    if url.scheme == "udpout":
        return UdpLinkSpec(bind_host=host or "127.0.0.1", bind_port=port)
    return UdpLinkSpec(gcs_host="127.0.0.1" if host in ANY_HOSTS else host, gcs_port=port)


def mock_specs(fleet: Sequence[VehicleConfig], mocks: MockFleetConfig) -> list[tuple[VehicleSpec, UdpLinkSpec]]:
    settings = {m.uav_id: m for m in mocks.vehicles}
    specs = []
    for v in fleet:
        s = settings[v.uav_id]
        spec = VehicleSpec(
            system_id=v.system_id,
            flavour=v.autopilot,
            mission_capacity=s.mission_capacity,
            fence_capacity=s.fence_capacity,
            rally_capacity=s.rally_capacity,
            home_lat_deg=s.home_lat_deg,
            home_lon_deg=s.home_lon_deg,
            home_alt_amsl_m=s.home_alt_amsl_m,
            default_speed_m_s=v.speed_m_s,
            time_scale=mocks.time_scale,
            name=v.uav_id,
            faults=s.faults,
        )
        specs.append((spec, link_for(v)))
    ports = [link.bind_port for _, link in specs if link.bind_port]
    if len(ports) != len(set(ports)):
        raise ConfigError("fleet", f"mock vehicles reached by udpout:// need a port each, got {sorted(ports)}")
    return specs


def run(args: argparse.Namespace) -> int:
    cfg = load_config(*args.config)
    if not cfg.fleet:
        raise ConfigError("fleet", "no [[fleet]] vehicles to mock")
    specs = mock_specs(cfg.fleet, cfg.mock_fleet)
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
