"""The work of one plan request, run in a planner worker thread: assemble, plan, persist, serialise."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from gcs.errors import ConfigError
from gcs.outputs.plan_geojson import plan_document
from gcs.planning.types import Planner, PlanningInputs, PlanOutcome, PlanRequest
from gcs.service.belief import observed, plan_time_s, utc_of
from gcs.service.incident import Assembler, Assembly, IncidentState
from gcs.service.jobs import PlanJob, ProgressFn
from gcs.service.protocol import Code, ServiceError, dumps
from gcs.service.store import Store, StoredPlan, utc_now
from gcs.service.times import now_us
from planner.errors import InfeasibleRequestError, InvalidScenarioError, NoFeasiblePathError, PlannerError
from planner.evaluate import DetectionParams
from planner.lost_person.heatmap import Heatmap
from planner.params import PlannerParams
from planner.scenario import GeoOrigin

logger = logging.getLogger(__name__)


def err_field(err: Exception) -> str | None:
    return getattr(err, "key", None) or getattr(err, "field", None) or None


def default_planner(params: PlannerParams) -> Planner:
    """The real planner (``gcs.planning.run.ScenarioPlanner``) with the daemon's ``[planner]`` parameters.
    Loads torch: the daemon calls it in a worker thread while it starts."""
    from gcs.planning.run import ScenarioPlanner

    return ScenarioPlanner(params)


def replan_planner(params: PlannerParams, time_limit_s: float, like: Planner | None = None) -> Planner:
    """The planner of automatic replans: :func:`replan_params`, each ``pos`` plan warm-started from the last;
    it shares the searcher tracks ``like`` (the daemon's planner) simulated, so that an incident's first replan
    after a plan does not simulate them again."""
    from gcs.planning.run import ScenarioPlanner

    light = replan_params(params, time_limit_s)
    if isinstance(like, ScenarioPlanner):
        return ScenarioPlanner(light, searchers=like.searchers, warm=True)
    return ScenarioPlanner(light, warm=True)


REPLAN_SEED_TIME_S = 1.0  # an automatic replan builds seeds (highest effort rate first) this long at most


def replan_params(params: PlannerParams, time_limit_s: float) -> PlannerParams:
    """The light parameters of automatic replans: the optimiser's ``time_limit_s``, seeds built for at most
    ``REPLAN_SEED_TIME_S`` (at least one) and no hold-out (a second particle draw costs about 2 s on ``wide``),
    so that a clue or track in -> new plan stored stays within seconds."""
    pos = replace(
        params.pos, seed_time_budget_s=min(params.pos.seed_time_budget_s, REPLAN_SEED_TIME_S), holdout=False
    )
    return replace(params, pos=pos, adam=replace(params.adam, time_budget_s=time_limit_s))


@dataclass(frozen=True, slots=True)
class PlanBelief:
    """The lost-person probability a plan was made on (its planning heatmap, :func:`planner.context.planning_heatmap`:
    over the flight window, hedged, with what was searched where the plan had tracks), on the plan's grid in the
    local frame at ``origin``; kept in memory for displays (the live map), never stored."""

    plan_id: str
    heatmap: Heatmap
    origin: GeoOrigin


@dataclass(frozen=True, slots=True)
class PlanDone:
    """A persisted plan: its summary record and the serialised reply (``plan.geojson`` with ``plan_id``), and the
    belief it was planned on."""

    record: StoredPlan
    payload: bytes
    belief: PlanBelief | None = None


@dataclass(frozen=True, slots=True)
class PlanContext:
    """What a plan run needs of the daemon; ``detection``: the base detection model of the tracks (``None``:
    plan from the search start on the prior, whatever the incident's clock)."""

    daemon_id: str
    assembler: Assembler
    store: Store
    planner: Planner
    stop: threading.Event
    detection: DetectionParams | None = None
    now_us: Callable[[], int] = now_us  # the daemon's clock (gcs.service.times.Clock)


def run_plan(ctx: PlanContext, job: PlanJob, state: IncidentState, progress: ProgressFn) -> PlanDone:
    """Blocking; raises :class:`ServiceError` with a code for everything that can go wrong."""
    t0 = time.perf_counter()
    progress("assembling", 0.0)
    assembly = ctx.assembler.assemble(state, job.params.request.uav_ids)
    inputs, at_utc = _at_plan_time(ctx, job, state, assembly)
    progress("assembling", 1.0)
    t1 = time.perf_counter()
    outcome = _call_planner(ctx.planner, inputs, job.params.request, ctx.stop, progress)
    document = plan_document(outcome)  # within planner_s, as ever (the planner used to build it)
    t2 = time.perf_counter()
    timing = {"assemble_s": t1 - t0, "planner_s": t2 - t1}
    _add_service_properties(document, job, assembly, state, ctx.daemon_id, timing)
    if at_utc is not None:
        document["properties"]["at_utc"] = at_utc
    summary = _summary(outcome)
    created = document["properties"]["created_utc"]
    record = StoredPlan(job.plan_id, job.incident, created, state.revision, job.params.as_json(), summary)
    ctx.store.put_plan(record, document, outcome.terrain)
    logger.info(
        "plan %s for %s: risk %.1f %% of no-UAV, planner %.2f s",
        job.plan_id,
        job.incident,
        summary["risk_pct_of_no_uav"],
        t2 - t1,
    )
    belief = PlanBelief(job.plan_id, outcome.context.heatmap, outcome.scenario.origin)
    return PlanDone(record, dumps(document), belief)


def _at_plan_time(
    ctx: PlanContext, job: PlanJob, state: IncidentState, assembly: Assembly
) -> tuple[PlanningInputs, str | None]:
    """The planner's inputs with what happened up to the plan time (``at_utc``, default now), and that time;
    unchanged inputs and ``None`` when the incident has no clock (no LKP ``time_utc``)."""
    if ctx.detection is None:
        return assembly.inputs, None
    at_s = plan_time_s(state.lkp, assembly.inputs.scenario.timing, job.params.at_us, ctx.now_us())
    if at_s is None or state.lkp is None:
        return assembly.inputs, None
    seen = observed(state, assembly, at_s, ctx.detection)
    return replace(assembly.inputs, observed=seen), utc_of(state.lkp, at_s)


def _call_planner(
    planner: Planner, inputs: PlanningInputs, request: PlanRequest, stop: threading.Event, progress: ProgressFn
) -> PlanOutcome:
    try:
        return planner.plan(inputs, request, should_stop=stop.is_set, progress=progress)
    except (InvalidScenarioError, InfeasibleRequestError, ConfigError) as err:
        raise ServiceError(Code.INVALID_REQUEST, str(err), err_field(err)) from None
    except NoFeasiblePathError as err:
        raise ServiceError(Code.PLANNING_FAILED, f"no feasible path: {err}") from None
    except (PlannerError, ValueError, RuntimeError, FloatingPointError) as err:
        logger.exception("planner failed")
        raise ServiceError(Code.PLANNING_FAILED, f"{type(err).__name__}: {err}") from None


def _add_service_properties(
    document: dict[str, Any],
    job: PlanJob,
    assembly: Assembly,
    state: IncidentState,
    daemon_id: str,
    timing: dict[str, float],
) -> None:
    """The daemon's top-level properties of the plan (``docs/api.md``, 5.1), added to its document."""
    document["properties"].update(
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


def _summary(outcome: PlanOutcome) -> dict[str, Any]:
    """The stored plan's summary (``status``'s ``plans``), from the outcome."""
    grid = outcome.scenario.grid
    return {
        "risk": outcome.result.risk,
        "risk_pct_of_no_uav": float(outcome.risk_pct_of_no_uav),
        "planning_time_s": float(outcome.planning_time_s),
        "stopped_early": bool(outcome.stopped_early),
        "uav_ids": list(outcome.uav_ids),
        "seed": outcome.seed,
        "grid": {"n_x": grid.n_x, "n_y": grid.n_y},
    }
