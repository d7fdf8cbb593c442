"""``sar-gcs serve``: run the command-post daemon until SIGINT or SIGTERM (API: ``docs/api.md``)."""

from __future__ import annotations

import argparse
import asyncio
import signal
import sys
from pathlib import Path
from typing import Any

from gcs.config.load import AppConfig, load_config
from gcs.errors import ConfigError
from gcs.service.daemon import Daemon
from gcs.web.server import WebServer, WebStartError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("serve", help="run the command-post daemon (Zenoh API, see docs/api.md)")
    p.add_argument("--config", type=Path, action="append", default=[], help="TOML merged over default.toml")
    p.add_argument("--data-dir", default=None, help="override service.data_dir")
    p.add_argument("--daemon-id", default=None, help="override service.daemon_id")
    p.add_argument("--incident", action="append", default=None, help="incident to own (repeatable; replaces)")
    p.add_argument("--listen", action="append", default=None, help="Zenoh endpoint to listen on (replaces)")
    p.add_argument("--connect", action="append", default=None, help="Zenoh endpoint to connect to (replaces)")
    p.set_defaults(run=run)


def app_config(args: argparse.Namespace) -> AppConfig:
    """The configuration files with the command-line overrides applied (validated by the one loader)."""
    service: dict[str, Any] = {}
    zenoh_table: dict[str, Any] = {}
    for name, key, table in (
        ("data_dir", "data_dir", service),
        ("daemon_id", "daemon_id", service),
        ("incident", "incidents", service),
        ("listen", "listen", zenoh_table),
        ("connect", "connect", zenoh_table),
    ):
        if getattr(args, name) is not None:
            table[key] = getattr(args, name)
    overrides = {k: v for k, v in (("service", service), ("zenoh", zenoh_table)) if v}
    return load_config(*args.config, overrides=overrides)


def run(args: argparse.Namespace) -> int:
    return asyncio.run(serve(app_config(args)))


async def serve(app: AppConfig) -> int:
    """Run the daemon until SIGINT/SIGTERM; prints one ``ready`` line on stdout once it serves."""
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    daemon = Daemon(app)
    daemon_stop = asyncio.Event()
    task = asyncio.create_task(daemon.run(daemon_stop))
    while not daemon.started.is_set() and not task.done():
        await asyncio.sleep(0.02)
    web = WebServer(app.http) if app.http.listen is not None else None
    code = 0
    if daemon.started.is_set():
        try:
            if web is not None:
                await web.start(daemon)
        except (WebStartError, ConfigError) as err:
            print(f"sar-gcs serve: {err}", file=sys.stderr, flush=True)
            stop.set()
            web, code = None, 1
        else:
            s, z = app.service, app.zenoh
            print(
                f"sar-gcs serve: daemon {s.daemon_id} ready: incidents {', '.join(s.incidents)}; zenoh {z.mode}, "
                f"listen {list(z.listen)}, connect {list(z.connect)}; data in {s.data_dir}"
                + (f"; map on {web.url}/" if web is not None else ""),
                flush=True,
            )
        await asyncio.wait([task, asyncio.create_task(stop.wait())], return_when=asyncio.FIRST_COMPLETED)
    if web is not None:
        await web.stop()
    daemon_stop.set()
    await task
    print(f"sar-gcs serve: daemon {app.service.daemon_id} stopped", file=sys.stderr, flush=True)
    return code
