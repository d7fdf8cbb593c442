"""``sar-gcs bench service``: the command-post daemon under load (a real ``sar-gcs serve`` child process).

1. ingest: 100 DEM tiles of 256 x 256 float32 pixels (GeoTIFF, UTM, 10 m) put over Zenoh; the time from the
   first put to the last acknowledgement (each tile validated and committed to SQLite before its ack);
2. then the embedded paper scenario's sectors, no-fly zones, LKP and three vehicles are put on top;
3. a plan runs while ``status`` is queried back to back: the median ``status`` round trip;
4. a second plan runs alone: its overhead is the client's round trip minus the time inside the planner.

JSON keys (a contract): ``dem_tiles``, ``ingest_time_s``, ``status_median_ms_during_plan``,
``plan_overhead_ms``, plus context (``tile_px``, ``status_samples``, ``status_p95_ms``, ``plan_round_trip_s``,
``planner_s``, ``assemble_ms``, ``grid_cells``, ``walkers``, ``time_limit_s``). Targets: ingest <= 5 s,
status <= 20 ms, overhead <= 100 ms.
"""

from __future__ import annotations

import argparse
import json
import os
import select
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
from pyproj import Transformer
from rasterio.io import MemoryFile
from rasterio.transform import from_origin

from gcs.config.fleet import VehicleConfig
from gcs.config.load import DEFAULT_SCENARIO, load_config
from gcs.config.network import ClientConfig
from gcs.errors import GcsError
from gcs.planning.world import build_scenario
from gcs.service.client import Client, PutItem
from gcs.service.scenario_inputs import scenario_inputs

ROOT = Path(__file__).resolve().parents[2]
FLEET = (
    VehicleConfig("uav1", "udpin://127.0.0.1:14541", 1, "px4", 8.0, 1200.0),
    VehicleConfig("uav2", "udpin://127.0.0.1:14542", 2, "ardupilot", 8.0, 1200.0),
    VehicleConfig("uav3", "udpin://127.0.0.1:14543", 3, "ardupilot", 8.0, 1200.0),
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("service", help="daemon ingest, status latency during a plan, plan request overhead")
    p.add_argument("--json", type=Path, default=None, help="also write the figures as JSON here")
    p.add_argument("--tiles", type=int, default=100, help="DEM tiles to ingest (default 100)")
    p.add_argument("--tile-px", type=int, default=256, help="tile width and height in pixels (default 256)")
    p.add_argument("--walkers", type=int, default=None, help="override lost_person.walkers for the plans")
    p.add_argument("--time-limit-s", type=float, default=3.0, help="planner time limit of each plan")
    p.set_defaults(run=run)


def utm_tiles(lon0: float, lat0: float, count: int, px: int, res_m: float = 10.0) -> list[PutItem]:
    """``count`` tiles in a square layout (UTM zone of the point), the point inside the middle tile."""
    zone = int((lon0 + 180.0) // 6.0) + 1
    crs = f"EPSG:{32600 + zone if lat0 >= 0 else 32700 + zone}"
    x0, y0 = Transformer.from_crs("EPSG:4326", crs, always_xy=True).transform(lon0, lat0)
    side = int(np.ceil(np.sqrt(count)))
    size_m = px * res_m
    west0 = x0 - (side // 2) * size_m - size_m / 4  # the point sits a quarter tile in from a corner
    south0 = y0 - (side // 2) * size_m - size_m / 4
    cols, rows = np.meshgrid(np.arange(px) + 0.5, np.arange(px) + 0.5)
    items = []
    for k in range(count):
        i, j = k % side, k // side
        west, north = west0 + i * size_m, south0 + (j + 1) * size_m
        x, y = west + cols * res_m, north - rows * res_m
        z = (600.0 + 30.0 * np.sin(x / 700.0) * np.cos(y / 900.0) + 0.002 * (x - x0)).astype(np.float32)
        with MemoryFile() as mem:
            with mem.open(
                driver="GTiff",
                width=px,
                height=px,
                count=1,
                dtype="float32",
                crs=crs,
                transform=from_origin(west, north, res_m, res_m),
                nodata=-9999.0,
            ) as ds:
                ds.write(z, 1)
            items.append(PutItem("dem", f"utm-{i:02d}-{j:02d}", bytes(mem.read())))
    return items


def write_config(directory: Path, endpoint: str, walkers: int | None) -> Path:
    lines = [
        "[service]",
        'daemon_id = "bench"',
        'incidents = ["bench"]',
        f'data_dir = "{directory / "data"}"',
        "prepare_debounce_s = 0.05",
        "[service.area]",
        "margin_m = 0.0",  # the paper's 400 m area (the tiles cover 25 km around it)
        "[zenoh]",
        f'listen = ["{endpoint}"]',
    ]
    if walkers is not None:
        lines += ["[lost_person]", f"walkers = {walkers}"]
    path = directory / "bench.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


class ServeProcess:
    """``sar-gcs serve --config FILE ...`` as a child process (its stderr in ``log``), stopped with SIGTERM."""

    def __init__(self, configs: Path | list[Path], log: Path) -> None:
        files = [configs] if isinstance(configs, Path) else configs
        env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
        self.log = log.open("w")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "gcs", "serve", *[a for c in files for a in ("--config", str(c))]],
            cwd=ROOT,
            env=env,
            stdout=subprocess.PIPE,
            stderr=self.log,
            text=True,
        )
        assert self.proc.stdout is not None
        ready, _, _ = select.select([self.proc.stdout], [], [], 60.0)
        line = self.proc.stdout.readline() if ready else ""
        if "ready" not in line:
            self.stop()
            raise GcsError(f"the daemon did not start: {line!r} {log.read_text()[-2000:]}")

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            self.proc.wait(60.0)
        if self.proc.stdout is not None:
            self.proc.stdout.close()
        self.log.close()


def free_endpoint() -> str:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def measure(client: Client, tiles: list[PutItem], inputs: list[PutItem], time_limit_s: float) -> dict[str, Any]:
    t0 = time.perf_counter()
    client.put_many(tiles)
    ingest_s = time.perf_counter() - t0
    client.put_many(inputs)
    deadline = time.monotonic() + 120.0
    while not (status := client.status())["ready"]:  # wait for the background mosaic (as an operator would)
        if status["problem"] or time.monotonic() > deadline:
            raise GcsError(f"the incident did not become ready: {status['problem'] or status['missing']}")
        time.sleep(0.05)
    latencies = status_during_plan(client, time_limit_s)
    t1 = time.perf_counter()
    doc = client.plan(time_limit_s=time_limit_s, seed=1, timeout_s=600.0)
    round_trip_s = time.perf_counter() - t1
    timing = doc["properties"]["service_timing_s"]
    return {
        "ingest_time_s": ingest_s,
        "status_median_ms_during_plan": 1000.0 * statistics.median(latencies),
        "status_p95_ms": 1000.0 * float(np.percentile(latencies, 95)),
        "status_samples": len(latencies),
        "plan_overhead_ms": 1000.0 * (round_trip_s - timing["planner_s"]),
        "plan_round_trip_s": round_trip_s,
        "planner_s": timing["planner_s"],
        "assemble_ms": 1000.0 * timing["assemble_s"],
        "grid_cells": status["terrain"]["grid"]["n_x"] * status["terrain"]["grid"]["n_y"],
    }


def status_during_plan(client: Client, time_limit_s: float) -> list[float]:
    box: dict[str, Any] = {}
    thread = threading.Thread(target=lambda: box.update(doc=client.plan(time_limit_s=time_limit_s, timeout_s=600.0)))
    thread.start()
    while client.status()["planning"]["running"] is None and thread.is_alive():
        time.sleep(0.01)
    latencies = []
    while thread.is_alive():
        t = time.perf_counter()
        running = client.status()["planning"]["running"]
        if running is not None:
            latencies.append(time.perf_counter() - t)
        time.sleep(0.005)
    thread.join()
    if "doc" not in box or not latencies:
        raise GcsError("the plan under load failed or finished before status could be measured")
    return latencies


def run(args: argparse.Namespace) -> int:
    app = load_config(DEFAULT_SCENARIO)
    cfg = app.scenario
    inputs = [i for i in scenario_inputs(cfg, FLEET, build_scenario(cfg).terrain) if i.kind != "dem"]
    tiles = utm_tiles(cfg.origin.lon_deg + 0.002, cfg.origin.lat_deg + 0.002, args.tiles, args.tile_px)
    with tempfile.TemporaryDirectory(prefix="sar-gcs-bench-") as tmp:
        endpoint = free_endpoint()
        daemon = ServeProcess(write_config(Path(tmp), endpoint, args.walkers), Path(tmp) / "serve.log")
        try:
            client_cfg = ClientConfig((endpoint,), "", "bench", 60.0, 60.0)
            with Client.open(client_cfg) as client:
                client.wait_for_daemon(30.0, owner=True)
                figures = measure(client, tiles, inputs, args.time_limit_s)
        finally:
            daemon.stop()
    result = {
        "dem_tiles": args.tiles,
        "tile_px": args.tile_px,
        **figures,
        "walkers": args.walkers or cfg.lost_person.walkers,
        "time_limit_s": args.time_limit_s,
    }
    print(table(result))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0


def table(r: dict[str, Any]) -> str:
    rows = [
        ("ingest", f"{r['dem_tiles']} tiles of {r['tile_px']}x{r['tile_px']}", f"{r['ingest_time_s']:.2f} s", "<= 5 s"),
        (
            "status during plan",
            f"median of {r['status_samples']} (p95 {r['status_p95_ms']:.1f} ms)",
            f"{r['status_median_ms_during_plan']:.2f} ms",
            "<= 20 ms",
        ),
        (
            "plan overhead",
            f"round trip {r['plan_round_trip_s']:.2f} s - planner {r['planner_s']:.2f} s",
            f"{r['plan_overhead_ms']:.1f} ms",
            "<= 100 ms",
        ),
    ]
    lines = [f"{'measure':<20} {'what':<44} {'result':>10}  target", "-" * 86]
    lines += [f"{a:<20} {b:<44} {c:>10}  {d}" for a, b, c, d in rows]
    lines.append(
        f"(plans: {r['grid_cells']} cells, {r['walkers']} walkers, planner time limit {r['time_limit_s']:g} s)"
    )
    return "\n".join(lines)
