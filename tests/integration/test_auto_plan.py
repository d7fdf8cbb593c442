"""``service.auto_plan`` and ``auto_upload``: once the inputs settle, a plan starts by itself and goes to the fleet."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from gcs.service.client import Client, PutItem
from gcs.service.daemon import Daemon
from gcs.service.embedded import RunningDaemon
from sitl_mocks.runner import MockRunner
from tests.integration.conftest import (
    CRAFT,
    FAST_UPLINK,
    daemon_app,
    endpoint,
    needs_planner,
    registrations,
    wait_until,
)


@needs_planner
def test_inputs_trigger_one_automatic_plan_and_upload(
    tmp_path: Path,
    open_client: Callable[..., Client],
    paper_items: list[PutItem],
    mocks: tuple[MockRunner, int],
) -> None:
    runner, port = mocks
    app = daemon_app(
        tmp_path,
        ("alpha",),
        listen=endpoint(),
        auto_plan=True,
        auto_upload=True,
        auto_plan_debounce_s=0.5,
        more={"uplink": FAST_UPLINK},
    )
    with RunningDaemon(Daemon(app)) as running:
        c = open_client(app, "alpha")
        events: list[dict[str, Any]] = []

        def record(sample: Any) -> None:
            events.append({"key": str(sample.key_expr), **json.loads(sample.payload.to_bytes())})

        sub = c.session.declare_subscriber("sar/alpha/*/progress", record)
        assert all(a["ok"] for a in c.put_many(registrations(paper_items, port)))  # many changes at once ...
        done = wait_until(
            lambda: [e for e in events if e["key"].endswith("upload/progress") and e["state"] in ("done", "failed")],
            120.0,
        )
        sub.undeclare()
        plans = {e["plan_id"] for e in events if e["key"].endswith("plan/progress")}
        assert len(plans) == 1  # ... one automatic plan
        (plan,) = c.status()["plans"]
        assert done[0]["state"] == "done" and done[0]["plan_id"] == plan["plan_id"]
        assert all(r["ok"] for r in done[0]["results"].values()) and sorted(done[0]["results"]) == [
            "uav1",
            "uav2",
            "uav3",
        ]
        document = running.daemon.store.plan_document(plan["plan_id"])
        assert document is not None and document["properties"]["auto"] is True
        for _, sysid, _ in CRAFT:
            assert runner.inspect(sysid, lambda v: v.store.count(0)) > 3  # the vehicles hold the automatic plan
