"""``sar-gcs bench web``: the live map on loopback in headless Chromium, on the ``wide`` incident by default.

A daemon with the map (in this process, Zenoh and HTTP on loopback) gets the scenario's inputs over Zenoh and
plans once; then:

1. first paint: a fresh browser page navigates to the map until every layer and overlay is drawn (the page's
   ``window.sarMap.firstPaintMs``, ms since navigation start): the first load (overlays rendered on demand)
   and the median of the loads after it;
2. live update delay: with the page open, an input is put over Zenoh; the time from the put until the page
   shows the new input revision (acknowledgement, event, fetch and redraw included);
3. ``status`` with the page open: the median Zenoh ``status`` round trip while the page reloads back to back.

JSON keys: ``scenario``, ``grid_cells``, ``features`` (items drawn, overlays and the curve included),
``first_paint_cold_ms``, ``first_paint_median_ms``,
``first_paint_max_ms``, ``loads``, ``update_delay_median_ms``, ``update_delay_max_ms``, ``updates``,
``status_median_ms_page_open``, ``status_samples``, ``plan_time_limit_s``. Targets (issue 12): first paint
<= 1000 ms, updates <= 1000 ms, status <= 20 ms.
"""

from __future__ import annotations

import argparse
import json
import statistics
import threading
import time
from pathlib import Path
from typing import Any

from gcs.bench.report import write_json
from gcs.config.load import SCENARIO_DIR, AppConfig, load_config
from gcs.demo import demo_fleet, free_tcp_port, free_udp_port
from gcs.errors import GcsError
from gcs.planning.world import build_scenario
from gcs.service.client import Client, PutItem
from gcs.service.daemon import Daemon
from gcs.service.embedded import RunningDaemon
from gcs.service.scenario_inputs import scenario_inputs
from gcs.web.browser import browser_missing, chromium_page, open_map
from gcs.web.server import WebServer

INCIDENT = "bench"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("web", help="the live map in headless Chromium: first paint, live update delay, status")
    p.add_argument("--scenario", type=Path, default=SCENARIO_DIR / "wide.toml", help="default config/scenarios/wide")
    p.add_argument("--time-limit-s", type=float, default=10.0, help="planner time limit of the one plan")
    p.add_argument("--loads", type=int, default=5, help="page loads measured (default 5)")
    p.add_argument("--updates", type=int, default=5, help="live updates measured (default 5)")
    p.add_argument("--json", type=Path, default=None, help="also write the figures as JSON here")
    p.set_defaults(run=run)


def bench_config(scenario: Path, data_dir: Path) -> AppConfig:
    ep = f"tcp/127.0.0.1:{free_tcp_port()}"
    return load_config(
        scenario,
        overrides={
            "service": {"daemon_id": "bench-web", "incidents": [INCIDENT], "data_dir": str(data_dir)},
            "zenoh": {"mode": "router", "listen": [ep], "connect": []},
            "client": {"connect": [ep], "incident": INCIDENT, "timeout_s": 600.0, "ack_timeout_s": 30.0},
            "http": {"listen": "127.0.0.1:0"},
        },
    )


def first_paints(url: str, loads: int) -> list[float]:
    out = []
    for _ in range(loads):
        with chromium_page() as page:  # a fresh browser each time: nothing cached in it
            out.append(open_map(page, url))
    return out


def update_delays(page: Any, client: Client, updates: int) -> list[float]:
    """Put the LKP again (a new revision each time) and time until the open page shows that revision."""
    lkp = client.status()["lkp"]
    delays = []
    for k in range(updates):
        feature = {"type": "Feature", "geometry": {"type": "Point", "coordinates": lkp["position"]},
                   "properties": {"subject_category": f"bench{k}"}}  # fmt: skip
        t0 = time.perf_counter()
        (ack,) = client.put_many([PutItem("lkp", "lkp", json.dumps(feature).encode())])
        page.wait_for_function(f"document.body.dataset.revision === '{ack['revision']}'", timeout=10_000)
        delays.append(time.perf_counter() - t0)
        time.sleep(0.2)
    return delays


def status_with_page(page: Any, url: str, client: Client, seconds: float = 6.0) -> list[float]:
    """``status`` round trips from a thread while the page reloads back to back (this thread drives it)."""
    stop = threading.Event()
    latencies: list[float] = []

    def query() -> None:
        while not stop.is_set():
            t = time.perf_counter()
            client.status()
            latencies.append(time.perf_counter() - t)
            time.sleep(0.01)

    thread = threading.Thread(target=query, daemon=True)
    thread.start()
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        open_map(page, url)
    stop.set()
    thread.join(10.0)
    return latencies


def measure(app: AppConfig, args: argparse.Namespace) -> dict[str, Any]:
    web = WebServer(app.http)
    fleet = demo_fleet(app, free_udp_port())
    scenario = build_scenario(app.scenario)
    with RunningDaemon(Daemon(app), companions=[web]), Client.open(app.client) as client:
        client.wait_for_daemon(30.0, owner=True)
        client.put_many(scenario_inputs(app.scenario, fleet, scenario.terrain))
        deadline = time.monotonic() + 120.0
        while not (status := client.status())["ready"]:
            if status["problem"] or time.monotonic() > deadline:
                raise GcsError(f"the incident did not become ready: {status['problem'] or status['missing']}")
            time.sleep(0.05)
        client.plan(time_limit_s=args.time_limit_s, timeout_s=600.0)
        url = web.url + "/"
        paints = first_paints(url, args.loads + 1)
        with chromium_page() as page:
            open_map(page, url)
            features = int(page.evaluate("Object.values(window.sarMap.counts).reduce((a, b) => a + b, 0)"))
            delays = update_delays(page, client, args.updates)
            latencies = status_with_page(page, url, client)
        grid = client.status()["terrain"]["grid"]
    return {
        "scenario": app.scenario.name,
        "grid_cells": grid["n_x"] * grid["n_y"],
        "features": features,
        "first_paint_cold_ms": paints[0],
        "first_paint_median_ms": statistics.median(paints[1:]),
        "first_paint_max_ms": max(paints[1:]),
        "loads": len(paints) - 1,
        "update_delay_median_ms": 1000.0 * statistics.median(delays),
        "update_delay_max_ms": 1000.0 * max(delays),
        "updates": len(delays),
        "status_median_ms_page_open": 1000.0 * statistics.median(latencies),
        "status_samples": len(latencies),
        "plan_time_limit_s": args.time_limit_s,
    }


def run(args: argparse.Namespace) -> int:
    why = browser_missing()
    if why is not None:
        raise GcsError(f"bench web needs a browser: {why}")
    import tempfile

    with tempfile.TemporaryDirectory(prefix="sar-gcs-bench-web-") as tmp:
        result = measure(bench_config(args.scenario, Path(tmp)), args)
    print(table(result))
    if args.json is not None:
        write_json(args.json, result)
    return 0


def table(r: dict[str, Any]) -> str:
    rows = [
        ("first paint, cold", f"{r['scenario']}: {r['grid_cells']} cells, {r['features']} drawn",
         f"{r['first_paint_cold_ms']:.0f} ms", "<= 1000 ms"),
        ("first paint, warm", f"median of {r['loads']} (max {r['first_paint_max_ms']:.0f} ms)",
         f"{r['first_paint_median_ms']:.0f} ms", "<= 1000 ms"),
        ("live update", f"put -> page redrawn, median of {r['updates']} (max {r['update_delay_max_ms']:.0f} ms)",
         f"{r['update_delay_median_ms']:.0f} ms", "<= 1000 ms"),
        ("status, page open", f"median of {r['status_samples']} while the page reloads",
         f"{r['status_median_ms_page_open']:.2f} ms", "<= 20 ms"),
    ]  # fmt: skip
    width = [max(len(row[i]) for row in rows) for i in range(4)]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(row, width, strict=True)) for row in rows)
