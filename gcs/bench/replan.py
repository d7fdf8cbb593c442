"""``sar-gcs bench replan``: clue in -> new plan stored, through a real ``sar-gcs serve`` child process.

The daemon runs the scenario (default ``wide.toml``) with ``service.auto_replan`` on. Its inputs are put over
Zenoh as an integrator would (DEM, sectors, no-fly zones, vehicles, and the LKP with a ``time_utc`` that puts
"now" ``--search-age-s`` into the search); the search manager's first ``pos`` plan is requested and waited for
(its searcher simulation is then kept for the replans, as in operations). Then ``--clues`` clues are put one at
a time, each at a random point within 300 m of the LKP, seen a minute ago: the latency of each is the time from
its put to the automatic plan appearing in ``status``. ``status`` is queried back to back throughout.

JSON keys (a contract): ``scenario``, ``clues``, ``replan_latency_s_median`` (the issue's figure: clue in ->
new plan stored), ``replan_latencies_s``, ``status_median_ms``, plus context (``status_p95_ms``,
``status_samples``, ``first_plan_s``, ``replan_planner_s``: the planner's own time of each replan,
``search_age_s``). Targets: replan <= 10 s on ``wide``, ``status`` <= 20 ms median throughout.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from gcs.bench.report import write_json
from gcs.bench.service import ServeProcess, free_endpoint
from gcs.config.load import AppConfig, load_config
from gcs.config.network import ClientConfig
from gcs.demo import demo_fleet, free_udp_port
from gcs.errors import GcsError
from gcs.geo.geodetic import LocalFrame
from gcs.planning.world import build_scenario
from gcs.service.client import Client
from gcs.service.scenario_inputs import scenario_inputs, with_lkp_time
from gcs.service.times import format_utc, now_us

SCENARIO = Path(__file__).resolve().parents[2] / "config" / "scenarios" / "wide.toml"
INCIDENT = "bench"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("replan", help="daemon: clue in -> automatic replan stored, and status meanwhile")
    p.add_argument("--scenario", type=Path, default=SCENARIO, help="scenario TOML (default wide.toml)")
    p.add_argument("--config", type=Path, action="append", default=[], help="extra TOML merged over it")
    p.add_argument("--clues", type=int, default=5, help="clues put one after another (default 5)")
    p.add_argument("--search-age-s", type=float, default=600.0, help="how far into the search 'now' is")
    p.add_argument("--seed", type=int, default=0, help="where the clues fall")
    p.add_argument("--json", type=Path, default=None, help="also write the figures as JSON here")
    p.set_defaults(run=run)


def write_config(directory: Path, endpoint: str) -> Path:
    path = directory / "bench.toml"
    path.write_text(
        "\n".join([
            "[service]",
            'daemon_id = "bench"',
            f'incidents = ["{INCIDENT}"]',
            f'data_dir = "{directory / "data"}"',
            "prepare_debounce_s = 0.05",
            "auto_replan = true",
            "[zenoh]",
            f'listen = ["{endpoint}"]',
        ])  # fmt: skip
        + "\n"
    )
    return path


def clue(frame: LocalFrame, xy_enu_m: np.ndarray, seen_us: int) -> bytes:
    lon, lat = frame.to_wgs84_deg(xy_enu_m[None])[0]
    return json.dumps({
        "type": "Feature",
        "geometry": {"type": "Point", "coordinates": [float(lon), float(lat)]},
        "properties": {"time_utc": format_utc(seen_us), "kind": "item", "confidence": 0.6},
    }).encode()  # fmt: skip


class StatusProbe:
    """``status`` round trips, back to back in a thread, until stopped."""

    def __init__(self, client: Client) -> None:
        self.client = client
        self.samples_s: list[float] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            t = time.perf_counter()
            self.client.status()
            self.samples_s.append(time.perf_counter() - t)
            time.sleep(0.02)

    def stop(self) -> list[float]:
        self._stop.set()
        self._thread.join(30.0)
        return self.samples_s


def wait_plans(client: Client, count: int, timeout_s: float) -> dict[str, Any]:
    """Poll ``status`` until it lists ``count`` plans; the newest."""
    deadline = time.monotonic() + timeout_s
    while True:
        status = client.status()
        if len(status["plans"]) >= count:
            return dict(status["plans"][-1])
        if time.monotonic() > deadline:
            raise GcsError(f"no plan {count} within {timeout_s:g} s (status: {status['planning']})")
        time.sleep(0.02)


def measure(client: Client, app: AppConfig, args: argparse.Namespace, lkp_us: int) -> dict[str, Any]:
    items = scenario_inputs(app.scenario, demo_fleet(app, free_udp_port()), build_scenario(app.scenario).terrain)
    client.put_many(with_lkp_time(items, lkp_us))
    deadline = time.monotonic() + 120.0
    while not (status := client.status())["ready"] or status["belief"] is None:
        if status["problem"] or time.monotonic() > deadline:
            raise GcsError(f"the incident did not become ready: {status['problem'] or status['missing']}")
        time.sleep(0.05)
    t0 = time.perf_counter()
    client.plan(method="pos", timeout_s=900.0)
    first_s = time.perf_counter() - t0
    frame, lkp = LocalFrame(app.scenario.origin), np.asarray(app.scenario.lost_person.lkp_enu_m)
    rng = np.random.default_rng(args.seed)
    probe = StatusProbe(client)
    latencies, planner_s = [], []
    try:
        for k in range(args.clues):
            angle, r = rng.uniform(0.0, 2.0 * np.pi), 300.0 * np.sqrt(rng.uniform())
            xy = lkp + r * np.array([np.cos(angle), np.sin(angle)])
            t = time.perf_counter()
            client.put("clues", f"c{k}", clue(frame, xy, now_us() - 60_000_000))
            plan = wait_plans(client, k + 2, 300.0)
            latencies.append(time.perf_counter() - t)
            planner_s.append(float(plan.get("planning_time_s", float("nan"))))
            print(f"clue {k + 1}: new plan stored after {latencies[-1]:.2f} s", flush=True)
            time.sleep(1.0)
    finally:
        samples = probe.stop()
    return {
        "replan_latency_s_median": statistics.median(latencies),
        "replan_latencies_s": latencies,
        "replan_planner_s": planner_s,
        "first_plan_s": first_s,
        "status_median_ms": 1000.0 * statistics.median(samples),
        "status_p95_ms": 1000.0 * float(np.percentile(samples, 95)),
        "status_samples": len(samples),
    }


def run(args: argparse.Namespace) -> int:
    if args.clues < 1:
        raise GcsError(f"--clues must be at least 1, got {args.clues}")
    app = load_config(args.scenario, *args.config)
    lkp_us = now_us() - round((app.scenario.timing.search_start_s + args.search_age_s) * 1e6)
    with tempfile.TemporaryDirectory(prefix="sar-gcs-replan-") as tmp:
        endpoint = free_endpoint()
        configs = [args.scenario, *args.config, write_config(Path(tmp), endpoint)]
        daemon = ServeProcess(configs, Path(tmp) / "serve.log")
        try:
            with Client.open(ClientConfig((endpoint,), "", INCIDENT, 60.0, 60.0)) as client:
                client.wait_for_daemon(30.0, owner=True)
                figures = measure(client, app, args, lkp_us)
        finally:
            daemon.stop()
    result = {"scenario": app.scenario.name, "clues": args.clues, **figures, "search_age_s": args.search_age_s}
    print(
        f"{result['scenario']}: clue in -> new plan stored, median {result['replan_latency_s_median']:.2f} s over "
        f"{args.clues} clues ({', '.join(f'{x:.1f}' for x in result['replan_latencies_s'])} s; target <= 10 s); "
        f"status median {result['status_median_ms']:.1f} ms (p95 {result['status_p95_ms']:.1f} ms, "
        f"{result['status_samples']} samples; target <= 20 ms); first plan {result['first_plan_s']:.1f} s"
    )
    if args.json is not None:
        write_json(args.json, result)
    return 0
