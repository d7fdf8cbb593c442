"""Persistence: a daemon killed with SIGKILL comes back with every acknowledged input and every plan."""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from gcs.config.load import load_config
from gcs.service.client import Client, PutItem
from tests.gcs.service.test_tracks import GPX, clue, track
from tests.integration.conftest import endpoint, planner_available, wait_until

ROOT = Path(__file__).resolve().parents[2]


def write_config(tmp_path: Path, ep: str) -> Path:
    path = tmp_path / "daemon.toml"
    path.write_text(
        f"[scenario]\nsearch_duration_s = 1200.0\n[lost_person]\nwalkers = 400\n"
        f'[service]\ndaemon_id = "restart"\nincidents = ["alpha"]\ndata_dir = "{tmp_path / "data"}"\n'
        f'prepare_debounce_s = 0.05\n[zenoh]\nlisten = ["{ep}"]\n[client]\nconnect = ["{ep}"]\n'
    )
    return path


class Served:
    """``sar-gcs serve`` as a child process."""

    def __init__(self, config: Path) -> None:
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "gcs", "serve", "--config", str(config)],
            cwd=ROOT,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        ready, _, _ = select.select([self.proc.stdout], [], [], 30.0)
        line = self.proc.stdout.readline() if ready and self.proc.stdout else ""
        if "ready" not in line:
            self.proc.kill()
            self.proc.wait(10.0)
            raise AssertionError(
                f"daemon did not start: {line!r} {self.proc.stderr.read() if self.proc.stderr else ''}"
            )

    def kill(self) -> None:
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(10.0)
        self.close()

    def terminate(self) -> int:
        self.proc.send_signal(signal.SIGTERM)
        code = self.proc.wait(20.0)
        self.close()
        return code

    def close(self) -> None:
        for pipe in (self.proc.stdout, self.proc.stderr):
            if pipe is not None:
                pipe.close()


@pytest.fixture
def config(tmp_path: Path) -> Path:
    return write_config(tmp_path, endpoint())


@pytest.fixture
def daemons(config: Path) -> Iterator[Callable[[], Served]]:
    started: list[Served] = []

    def start() -> Served:
        started.append(Served(config))
        return started[-1]

    yield start
    for s in started:
        if s.proc.poll() is None:
            s.kill()
        s.close()


def comparable(status: dict[str, Any]) -> dict[str, Any]:
    """The status without what legitimately changes across a restart."""
    return {k: v for k, v in status.items() if k not in ("at_utc", "terrain", "planning", "ready")}


def test_sigkill_loses_nothing_acknowledged(
    config: Path, daemons: Callable[[], Served], paper_items: list[PutItem]
) -> None:
    app = load_config(config)
    first = daemons()
    with Client.open(app.client, "alpha") as c:
        c.wait_for_daemon(10.0)
        assert all(a["ok"] for a in c.put_many(paper_items))
        assert c.put("wind", "wind", b'{"speed_m_s": 4.0, "from_deg": 225.0}')["ok"]
        assert c.put("tracks", "team3", json.dumps(track(3, 0)).encode())["ok"]  # a track in two halves
        assert c.put("tracks", "team3", GPX % b"")["ok"]  # ... the second one GPX
        assert c.put("clues", "boot", json.dumps(clue()).encode())["ok"]
        c.delete("nofly", "mast")
        plan_id = None
        if planner_available():
            plan_id = c.plan(time_limit_s=1.0, timeout_s=120.0)["properties"]["plan_id"]
        # the last input is acknowledged, then the daemon dies without any chance to clean up
        last = c.put("nofly", "late", next(i for i in paper_items if i.kind == "nofly").payload)
        before = wait_until(lambda: (s := c.status())["terrain"] and s["terrain"]["revision"] == s["revision"] and s)
    first.kill()
    assert last["revision"] == before["revision"] == len(paper_items) + 6
    assert before["wind"]["speed_m_s"] == 4.0 and before["wind"]["source"] == "put"
    assert [(t["track_id"], t["vertices"]) for t in before["tracks"]] == [("team3", 5)]
    assert [k["clue_id"] for k in before["clues"]] == ["boot"]

    second = daemons()
    with Client.open(app.client, "alpha") as c:
        c.wait_for_daemon(10.0)
        after = wait_until(lambda: (s := c.status())["terrain"] and s["terrain"]["revision"] == s["revision"] and s)
        assert comparable(after) == comparable(before)  # the wind, tracks and clues too: replayed from the store
        assert [z["zone_id"] for z in after["nofly"]] == ["late", "powerline-pylon"]
        assert after["ready"] and after["terrain"]["coverage_fraction"] == 1.0
        if plan_id is not None:
            assert [p["plan_id"] for p in after["plans"]] == [plan_id]
        assert c.put("lkp", "lkp", next(i for i in paper_items if i.kind == "lkp").payload)["revision"] == (
            last["revision"] + 1
        )
    assert second.terminate() == 0  # a graceful stop exits cleanly
