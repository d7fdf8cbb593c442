"""``sar-gcs exercise``: a whole incident simulated through the real daemon and flying mock vehicles
(:mod:`gcs.exercise.run`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from gcs.config.load import SCENARIO_DIR


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("exercise", help="simulate a whole incident: daemon, flying mock fleet, ground teams")
    p.add_argument("--scenario", type=Path, default=SCENARIO_DIR / "wide.toml")
    p.add_argument("--config", type=Path, action="append", default=[])
    p.add_argument("--seed", type=int, default=0, help="the incident: lost-person world, hidden person, teams")
    p.add_argument("--out", type=Path, default=Path("out/exercise"))
    p.add_argument("--time-scale", type=float, default=30.0,
                   help="simulated seconds per wall second (mocks and the daemon clock)")  # fmt: skip
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from gcs.exercise.run import run_exercise

    if not args.time_scale > 0:
        raise SystemExit(f"sar-gcs exercise: --time-scale must be > 0, got {args.time_scale}")
    result = run_exercise((args.scenario, *args.config), args.seed, args.out, args.time_scale, print)
    outcome = "not found" if result.found is None else (
        f"found after {result.found.time_s / 60:.1f} min by a {result.found.by}")  # fmt: skip
    print(f"sar-gcs exercise: {result.sorties} sorties, person {outcome}; wrote "
          + ", ".join(str(f) for f in result.files))  # fmt: skip
    return 0
