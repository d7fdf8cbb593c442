"""``service.auto_plan``: a plan starts by itself once the inputs have settled (debounced)."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from gcs.service.client import Client, PutItem
from gcs.service.daemon import Daemon, RunningDaemon
from tests.integration.conftest import daemon_app, endpoint, needs_planner, wait_until


@needs_planner
def test_inputs_trigger_one_automatic_plan(
    tmp_path: Path, open_client: Callable[..., Client], paper_items: list[PutItem]
) -> None:
    app = daemon_app(tmp_path, ("alpha",), listen=endpoint(), auto_plan=True, auto_plan_debounce_s=0.5)
    with RunningDaemon(Daemon(app)) as running:
        c = open_client(app, "alpha")
        progress: list[dict[str, Any]] = []
        sub = c.session.declare_subscriber(
            "sar/alpha/plan/progress", lambda s: progress.append(json.loads(s.payload.to_bytes()))
        )
        assert all(a["ok"] for a in c.put_many(paper_items))  # many changes in quick succession ...
        done = wait_until(lambda: [p for p in progress if p["state"] == "done"], 120.0)
        sub.undeclare()
        assert len({p["plan_id"] for p in progress}) == 1 and done[0]["auto"] is True  # ... one plan
        (plan,) = c.status()["plans"]
        assert plan["plan_id"] == done[0]["plan_id"] and plan["inputs_revision"] == len(paper_items)
        document = running.daemon.store.plan_document(plan["plan_id"])
        assert document is not None and document["properties"]["auto"] is True
