"""The ``sar-gcs`` command line: one entry point, one module per subcommand under ``gcs.commands``."""

from __future__ import annotations

import argparse
import importlib
import logging.config
import sys
from collections.abc import Sequence

from gcs.errors import GcsError
from planner.errors import PlannerError

# Each module defines ``register(subparsers)``, which adds its parser and sets ``run=callable(args) -> int``.
COMMAND_MODULES = (
    "gcs.commands.demo",
    "gcs.commands.simulate",
    "gcs.commands.plan",
    "gcs.commands.bench",
    "gcs.commands.mission",
    "gcs.commands.upload",
    "gcs.commands.mock_fleet",
    "gcs.commands.serve",
    "gcs.commands.request",
    "gcs.commands.put",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="sar-gcs", description="Search-and-rescue UAV ground station planner")
    parser.add_argument("--log-level", default="WARNING", help="logging level (default WARNING)")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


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
    args = build_parser().parse_args(argv)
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
