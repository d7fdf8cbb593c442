"""The work of one plan request, run in a planner worker thread: assemble, plan, persist, serialise."""

from __future__ import annotations

import copy
import functools
import importlib
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from gcs.errors import ConfigError
from gcs.service.incident import Assembler, Assembly, IncidentState
from gcs.service.jobs import PlanFunction, PlanJob, ProgressFn
from gcs.service.protocol import Code, ServiceError, dumps
from gcs.service.requests import PlanParams
from gcs.service.store import Store, StoredPlan, utc_now
from planner.errors import InfeasibleRequestError, InvalidScenarioError, NoFeasiblePathError, PlannerError

logger = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class Planner:
    """The planning function, the request type it takes, and the daemon's default seed."""

    plan: PlanFunction
    request_type: Callable[..., Any]
    default_seed: int = 0

    def make_request(self, params: PlanParams) -> Any:
        """The planner's request for ``params``; its validation errors become ``invalid_request``."""
        try:
            return self.request_type(
                uav_ids=params.uav_ids,
                budget_m=params.budget_m,
                seed=self.default_seed if params.seed is None else params.seed,
                time_limit_s=params.time_limit_s,
                method=params.method,
            )
        except (ConfigError, InvalidScenarioError) as err:
            raise ServiceError(Code.INVALID_REQUEST, str(err).split(": ", 1)[-1], err_field(err)) from None


def err_field(err: Exception) -> str | None:
    return getattr(err, "key", None) or getattr(err, "field", None) or None


def default_planner(params: Any = None, default_seed: int = 0) -> Planner:
    """``gcs.planning.run.plan_scenario`` (with the daemon's ``[planner]`` parameters) and ``PlanRequest``."""
    try:
        planning = importlib.import_module("gcs.planning.run")
    except ImportError as err:
        raise ServiceError(Code.UNAVAILABLE, f"the planner (gcs.planning.run) is not available: {err}") from None
    plan = functools.partial(planning.plan_scenario, planner=params) if params is not None else planning.plan_scenario
    return Planner(plan, planning.PlanRequest, default_seed)


@dataclass(frozen=True, slots=True)
class PlanDone:
    """A persisted plan: its summary record and the serialised reply (``plan.geojson`` with ``plan_id``)."""

    record: StoredPlan
    payload: bytes


@dataclass(frozen=True, slots=True)
class PlanContext:
    daemon_id: str
    assembler: Assembler
    store: Store
    planner: Planner
    stop: threading.Event


def run_plan(ctx: PlanContext, job: PlanJob, state: IncidentState, progress: ProgressFn) -> PlanDone:
    """Blocking; raises :class:`ServiceError` with a code for everything that can go wrong."""
    t0 = time.perf_counter()
    progress("assembling", 0.0)
    assembly = ctx.assembler.assemble(state, job.params.uav_ids)
    progress("assembling", 1.0)
    t1 = time.perf_counter()
    outcome = _call_planner(ctx.planner, assembly, job.request, ctx.stop, progress)
    t2 = time.perf_counter()
    document = _document(outcome, job, assembly, state, ctx.daemon_id, {"assemble_s": t1 - t0, "planner_s": t2 - t1})
    summary = _summary(outcome, document, assembly)
    created = document["properties"]["created_utc"]
    record = StoredPlan(job.plan_id, job.incident, created, state.revision, job.params.as_json(), summary)
    ctx.store.put_plan(record, document, getattr(outcome, "terrain", None) or assembly.scenario.terrain)
    logger.info(
        "plan %s for %s: risk %.1f %% of no-UAV, planner %.2f s",
        job.plan_id,
        job.incident,
        summary["risk_pct_of_no_uav"],
        t2 - t1,
    )
    return PlanDone(record, dumps(document))


def _call_planner(
    planner: Planner, assembly: Assembly, request: Any, stop: threading.Event, progress: ProgressFn
) -> Any:
    try:
        return planner.plan(assembly.cfg, assembly.scenario, request, should_stop=stop.is_set, progress=progress)
    except (InvalidScenarioError, InfeasibleRequestError, ConfigError) as err:
        raise ServiceError(Code.INVALID_REQUEST, str(err), err_field(err)) from None
    except NoFeasiblePathError as err:
        raise ServiceError(Code.PLANNING_FAILED, f"no feasible path: {err}") from None
    except (PlannerError, ValueError, RuntimeError, FloatingPointError) as err:
        logger.exception("planner failed")
        raise ServiceError(Code.PLANNING_FAILED, f"{type(err).__name__}: {err}") from None


def _document(
    outcome: Any, job: PlanJob, assembly: Assembly, state: IncidentState, daemon_id: str, timing: dict[str, float]
) -> dict[str, Any]:
    document: dict[str, Any] = copy.deepcopy(outcome.geojson)
    props = document.setdefault("properties", {})
    props.update(
        {
            "plan_id": job.plan_id,
            "incident": job.incident,
            "daemon_id": daemon_id,
            "created_utc": utc_now(),
            "inputs_revision": state.revision,
            "request": job.params.as_json(),
            "auto": job.auto,
            "lost_person_model": assembly.lost_person_model,
            "terrain_coverage_fraction": assembly.mosaic.coverage_fraction,
            "service_timing_s": {k: round(v, 6) for k, v in timing.items()},
        }
    )
    return document


def _summary(outcome: Any, document: dict[str, Any], assembly: Assembly) -> dict[str, Any]:
    props = document["properties"]
    uav_ids = [
        f["properties"]["uav_id"]
        for f in document.get("features", [])
        if isinstance(f, dict) and f.get("properties", {}).get("kind") == "uav_path"
    ]
    return {
        "risk": props.get("risk"),
        "risk_pct_of_no_uav": float(outcome.risk_pct_of_no_uav),
        "planning_time_s": float(outcome.planning_time_s),
        "stopped_early": bool(outcome.stopped_early),
        "uav_ids": uav_ids,
        "seed": props.get("seed"),
        "grid": {"n_x": assembly.scenario.grid.n_x, "n_y": assembly.scenario.grid.n_y},
    }
