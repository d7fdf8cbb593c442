"""``sar-gcs demo``: the main job on the embedded default scenario, writing to ``out/demo/``."""

from __future__ import annotations

import argparse
from pathlib import Path

from gcs.commands.simulate import add_world_arguments, run_world, summary, write_world_outputs


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="run the whole pipeline on the embedded default scenario")
    add_world_arguments(p)
    p.set_defaults(models="all")
    p.add_argument("--out", type=Path, default=Path("out/demo"), help="output directory (default out/demo)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    result = run_world(args)
    write_world_outputs(result, args.out)
    print(summary(result, args.out))
    return 0
