"""Plan requests: one queue per incident, run one at a time per incident in worker threads.

A request is admitted to its incident's queue (or refused with ``busy`` when the policy is ``reject`` and a
plan is running, or the queue is full), then runs in the plan executor, never on the event loop, so ingest
and ``status`` stay responsive. Two requests for one incident never interleave. ``max_parallel_plans`` bounds
the plans running at once across incidents. The planner is told to stop (``should_stop``) at shutdown.
Progress goes to ``sar/<incident>/plan/progress`` (throttled per stage).
"""

from __future__ import annotations

import asyncio
import logging
import threading
import time
import uuid
from collections import deque
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import Any

from gcs.service.protocol import Code, ServiceError
from gcs.service.requests import PlanParams

logger = logging.getLogger(__name__)

ProgressFn = Callable[[str, float], None]


def new_plan_id() -> str:
    """Sortable and unique: ``p<UTC time>-<8 hex>``; a valid key chunk and file name."""
    return f"p{datetime.now(UTC).strftime('%Y%m%dT%H%M%S')}-{uuid.uuid4().hex[:8]}"


@dataclass(eq=False, slots=True)
class PlanJob:
    """One admitted plan request (``params.request`` is what the planner gets); ``future`` resolves to whatever
    ``run`` returns."""

    incident: str
    params: PlanParams
    plan_id: str
    future: asyncio.Future[Any]
    queued_at: float = field(default_factory=time.monotonic)
    auto: bool = False
    replan: bool = False  # an automatic replan on the updated belief (planned with the light parameters)


class ProgressThrottle:
    """Forwards ``(stage, fraction)`` at most every ``interval_s`` per stage (always the first and the last)."""

    def __init__(self, sink: ProgressFn, interval_s: float) -> None:
        self.sink = sink
        self.interval_s = interval_s
        self._stage = ""
        self._last = 0.0

    def __call__(self, stage: str, fraction: float) -> None:
        now = time.monotonic()
        if stage != self._stage or fraction >= 1.0 or now - self._last >= self.interval_s:
            self._stage, self._last = stage, now
            self.sink(stage, float(fraction))


class PlanScheduler:
    """Per-incident queues in front of a thread pool."""

    def __init__(self, policy: str, depth: int, max_parallel: int) -> None:
        self.policy = policy
        self.depth = depth
        self.executor = ThreadPoolExecutor(max_workers=max_parallel, thread_name_prefix="planner")
        self.stop_event = threading.Event()
        self._pending: dict[str, deque[PlanJob]] = {}
        self._running: dict[str, PlanJob] = {}
        self._workers: dict[str, asyncio.Task[None]] = {}

    def running(self, incident: str) -> PlanJob | None:
        return self._running.get(incident)

    def queued(self, incident: str) -> list[PlanJob]:
        return list(self._pending.get(incident, ()))

    def admit(self, job: PlanJob, run: Callable[[PlanJob], Any]) -> int:
        """Queue ``job`` (``run(job)`` is awaited for it later); its position (0 = next). Raises ``busy``."""
        if self.stop_event.is_set():
            raise ServiceError(Code.SHUTTING_DOWN, "the daemon is shutting down")
        queue = self._pending.setdefault(job.incident, deque())
        busy = job.incident in self._running or bool(queue)
        if busy and (self.policy == "reject" or len(queue) >= self.depth):
            current = self._running.get(job.incident)
            raise ServiceError(
                Code.BUSY,
                f"a plan is already running for incident {job.incident!r}"
                + (f" (plan {current.plan_id})" if current else "")
                + (f" and {len(queue)} are queued (limit {self.depth})" if self.policy == "queue" else "")
                + "; retry when it is done",
                running_plan_id=current.plan_id if current else None,
                queued=len(queue),
            )
        queue.append(job)
        if job.incident not in self._workers:
            worker = asyncio.get_running_loop().create_task(self._drain(job.incident, run))
            self._workers[job.incident] = worker
        return len(queue) - 1 + (1 if job.incident in self._running else 0)

    async def _drain(self, incident: str, run: Callable[[PlanJob], Any]) -> None:
        queue = self._pending[incident]
        try:
            while queue:
                job = queue.popleft()
                self._running[incident] = job
                try:
                    result = await run(job)
                    if not job.future.done():
                        job.future.set_result(result)
                except Exception as exc:  # delivered to the waiting query handler
                    if not job.future.done():
                        job.future.set_exception(exc)
                finally:
                    del self._running[incident]
        finally:
            del self._workers[incident]

    async def shutdown(self, timeout_s: float) -> None:
        """Refuse new jobs, fail queued ones, ask running planners to stop and wait for them."""
        self.stop_event.set()
        for queue in self._pending.values():
            while queue:
                job = queue.popleft()
                if not job.future.done():
                    job.future.set_exception(ServiceError(Code.SHUTTING_DOWN, "the daemon is shutting down"))
        workers = list(self._workers.values())
        if workers:
            _, late = await asyncio.wait(workers, timeout=timeout_s)
            if late:
                logger.warning("%d plan(s) did not stop within %.1f s", len(late), timeout_s)
        self.executor.shutdown(wait=False, cancel_futures=True)
