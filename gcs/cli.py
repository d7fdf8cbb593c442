"""The ``sar-gcs`` command line: one entry point, one module per subcommand under ``gcs.commands``."""

from __future__ import annotations

import argparse
import importlib
import logging.config
import sys
from collections.abc import Sequence

from gcs.errors import GcsError
from planner.errors import PlannerError

# name -> (module, one-line help). Each module defines ``register(subparsers)``, which adds the full parser
# and sets ``run=callable(args) -> int``. Only the chosen command's module is imported, so a quick command
# (put, request, status) does not pay for loading the planner's numerical stack.
COMMANDS = {
    "demo": ("gcs.commands.demo", "daemon + mock fleet + client on the embedded scenario: plan, upload, verify"),
    "simulate": ("gcs.commands.simulate", "simulate lost persons and searchers for a scenario; write pictures"),
    "plan": ("gcs.commands.plan", "plan UAV paths for a scenario; write plan.geojson, pictures and GeoTIFFs"),
    "bench": ("gcs.commands.bench", "run a benchmark (world, paper, scale, mission, upload, service)"),
    "mission": ("gcs.commands.mission", "convert plan.geojson into QGC .plan files, KML and a summary (no upload)"),
    "upload": ("gcs.commands.upload", "convert plan.geojson for the configured fleet and upload the missions"),
    "mock-fleet": ("gcs.commands.mock_fleet", "run mock PX4/ArduPilot autopilots for the [[fleet]] of a config"),
    "serve": ("gcs.commands.serve", "run the command-post daemon (Zenoh API, see docs/api.md)"),
    "request": ("gcs.commands.request", "query a running daemon: plan, upload, status, mission"),
    "put": ("gcs.commands.put", "send a sector, DEM tile, no-fly zone, LKP or vehicle registration to the daemon"),
    "export": ("gcs.commands.export", "write a plan as a CalTopo/SARTopo GeoJSON import or as GPX 1.1 routes"),
    "exercise": ("gcs.commands.exercise", "simulate a whole incident: daemon, flying mock fleet, ground teams"),
    "sample-dem": ("gcs.commands.sample_dem", "write a window of matplotlib's SRTM sample DEM as a GeoTIFF"),
}


def build_parser(selected: str | None = None) -> argparse.ArgumentParser:
    """The parser; with ``selected``, only that command's module is imported (the others get a stub)."""
    parser = argparse.ArgumentParser(prog="sar-gcs", description="Search-and-rescue UAV ground station planner")
    parser.add_argument("--log-level", default="WARNING", help="logging level (default WARNING)")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module, help_text) in COMMANDS.items():
        if selected is None or name == selected:
            importlib.import_module(module).register(sub)
        else:
            sub.add_parser(name, help=help_text)
    return parser


def _selected_command(argv: Sequence[str]) -> str:
    """The subcommand named in ``argv`` (skipping ``--log-level VALUE``), or ``""`` if none is."""
    skip = False
    for token in argv:
        if skip:
            skip = False
        elif token == "--log-level":
            skip = True
        elif not token.startswith("-"):
            return token if token in COMMANDS else ""
    return ""


def configure_logging(level: str) -> None:
    """The one place logging is configured (library modules only create named loggers)."""
    logging.config.dictConfig(
        {
            "version": 1,
            "disable_existing_loggers": False,
            "formatters": {"plain": {"format": "%(asctime)s %(levelname)s %(name)s: %(message)s"}},
            "handlers": {"stderr": {"class": "logging.StreamHandler", "formatter": "plain"}},
            "root": {"handlers": ["stderr"], "level": level.upper()},
        }
    )


def main(argv: Sequence[str] | None = None) -> int:
    tokens = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(_selected_command(tokens)).parse_args(tokens)
    configure_logging(args.log_level)
    try:
        return int(args.run(args))
    except (GcsError, PlannerError) as err:
        print(f"sar-gcs {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"sar-gcs {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
