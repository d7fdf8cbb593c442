"""``sar-gcs bench NAME``: benchmarks with printed tables and optional JSON (not timed tests)."""

from __future__ import annotations

import argparse
import importlib

# Each module defines ``register(subparsers)`` like the top-level commands.
BENCH_MODULES = (
    "gcs.bench.world",
    "gcs.bench.paper",
    "gcs.bench.scale",
    "gcs.bench.mission",
    "gcs.bench.upload",
    "gcs.bench.service",
    "gcs.bench.replan",
    "gcs.bench.exercise",
    "gcs.bench.web",
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="run a benchmark (world, paper, scale, mission, upload, ...)")
    bench_sub = p.add_subparsers(dest="bench", required=True, metavar="BENCH")
    for name in BENCH_MODULES:
        importlib.import_module(name).register(bench_sub)
