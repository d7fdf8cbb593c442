"""``sar-gcs serve``: the command-post daemon's lifecycle and its query handlers.

Startup opens the store (and its lock), loads the incidents, opens the Zenoh session, refuses to start when a
live daemon already owns one of its incidents, opens the fleet uplink (one MAVSDK instance on its own thread,
connected to every known vehicle), then declares its liveliness tokens, the ingest subscribers and the
queryables, and starts following the vehicles (``gcs.service.follow``). Shutdown (SIGINT/SIGTERM) refuses new
queries, stops running planners (they return the best plan so far), stores the flown tracks' pending points,
waits up to ``service.shutdown_timeout_s``, undeclares everything and closes the fleet (within
``service.shutdown_timeout_s`` too); an ``AsyncExitStack`` closes only what was opened. See ``docs/api.md``
for the key space.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import threading
from collections.abc import Callable
from typing import Any

import zenoh

from gcs.config.load import AppConfig
from gcs.errors import GcsError
from gcs.planning.types import Planner
from gcs.service import protocol as p
from gcs.service.belief import BeliefResult, BeliefService, plan_time_s
from gcs.service.bridge import Reply, ZenohBridge, parameters_of, payload_of
from gcs.service.fleetops import FleetOps
from gcs.service.flown import FlownTracks
from gcs.service.follow import Follower
from gcs.service.incident import Assembler, missing_inputs
from gcs.service.ingest import Ingestor
from gcs.service.intake import intake_rules
from gcs.service.jobs import PlanJob, PlanScheduler, ProgressThrottle, new_plan_id
from gcs.service.planwork import PlanBelief, PlanContext, PlanDone, default_planner, replan_planner, run_plan
from gcs.service.protocol import Code, ServiceError
from gcs.service.registry import Incidents, Prepared, load_incidents
from gcs.service.requests import (
    PlanParams,
    check_item_id,
    parse_belief_request,
    parse_plan_ref,
    parse_plan_request,
    parse_upload_request,
    valid_incident,
)
from gcs.service.status import status_document
from gcs.service.store import Store, utc_now
from gcs.service.times import Clock
from gcs.service.uplink import DefaultUplink, Uplink, mission_json
from gcs.service.zsession import daemon_session_config, open_session
from planner.belief_update import total_variation

logger = logging.getLogger(__name__)


# Told of every change a display shows, on the event loop: ``(incident, kind, details)`` with kind ``inputs``
# (details: ``revision``), ``prepared``, ``plan`` (a plan progress message) or ``upload`` (an upload progress message).
Listener = Callable[[str, str, dict[str, Any]], None]


class ServiceStartError(GcsError):
    """The daemon cannot start (data directory locked, incident owned elsewhere, Zenoh unreachable)."""


class Daemon:
    """One ``sar-gcs serve`` instance. ``planner_factory`` and ``uplink`` default to the real ones."""

    def __init__(
        self,
        app: AppConfig,
        planner_factory: Callable[[], Planner] | None = None,
        uplink: Uplink | None = None,
    ) -> None:
        self.app = app
        self.cfg = app.service
        self.clock = Clock(self.cfg.clock_rate)  # the wall clock, or a faster one in simulations
        self.planner_factory = planner_factory or (lambda: default_planner(app.planner))
        # automatic replans: the real planner with light parameters (an injected planner plans them itself)
        self._replan_factory: Callable[[], Planner] | None = (
            None
            if planner_factory is not None
            else (lambda: replan_planner(app.planner, app.service.replan_time_limit_s, self._planner.result()))
        )
        self._replan_planner: Planner | None = None
        self.uplink: Uplink = uplink if uplink is not None else DefaultUplink(app)
        self.scheduler = PlanScheduler(
            self.cfg.plan_queue_policy, self.cfg.limits.plan_queue_depth, self.cfg.max_parallel_plans
        )
        self.owners: dict[str, set[str]] = {}
        self.progress: dict[str, dict[str, Any]] = {}
        self.plan_beliefs: dict[str, PlanBelief] = {}  # the latest plan's belief per incident (displays)
        self.started = threading.Event()
        self._listeners: list[Listener] = []
        self._timers: dict[tuple[str, str], asyncio.TimerHandle] = {}
        self._tasks: set[asyncio.Task[Any]] = set()
        self.beliefs: dict[str, BeliefResult] = {}  # the last belief computed per incident (status reads it)
        self._belief_ref: dict[str, Any] = {}  # per incident: the belief vector the last replan was made on
        self._observed_kinds: dict[str, set[str]] = {}  # observation kinds since the last belief refresh

    # --- lifecycle ------------------------------------------------------------------------------------------
    async def run(self, stop: asyncio.Event) -> None:
        async with contextlib.AsyncExitStack() as stack:
            await self._startup(stack)
            self.started.set()
            await stop.wait()
            await self._shutdown()

    async def _startup(self, stack: contextlib.AsyncExitStack) -> None:
        self.loop = asyncio.get_running_loop()
        self.store = await asyncio.to_thread(Store.open, self.cfg.data_dir)
        stack.callback(self.store.close)
        rules = intake_rules(self.app)
        self.incidents: Incidents = await asyncio.to_thread(load_incidents, self.store, self.cfg.incidents, rules)
        self.assembler = Assembler(
            self.app.scenario,
            self.cfg,
            self.app.fleet,
            lambda inc, tile: self.store.payload(inc, "dem", tile),
            battery=self.battery_fraction,
        )
        self.belief = BeliefService(self.assembler, self.app.evaluation.detection)
        session = await asyncio.to_thread(open_session, daemon_session_config(self.app.zenoh), "zenoh")
        stack.callback(session.close)
        await asyncio.to_thread(self._check_owners, session)
        self.bridge = ZenohBridge(session, self.loop)
        self.fleetops = FleetOps(
            self.store,
            self.incidents,
            self.app.fleet,
            self.uplink,
            self._publish_upload,
            self._from_thread,
            self.cfg.upload_timeout_s,
        )
        await self.fleetops.open()  # the long-lived MAVSDK fleet, on its own thread and event loop
        stack.push_async_callback(self.fleetops.close, self.cfg.shutdown_timeout_s)
        self.ingestor = Ingestor(
            self.cfg, self.store, self.incidents, self.bridge, self.route, rules, self._changed, self._observed
        )
        self._declare()
        self._ingest_task = self._spawn(self.ingestor.run())
        self.follower = self._follower(rules.tracks.camera_fov_deg)
        if self.cfg.telemetry.follow:
            self.follower.start()
        # The planner (torch) loads in the background; the first plan request waits for it if need be.
        self._planner: asyncio.Future[Planner] = self.loop.run_in_executor(None, self.planner_factory)
        self._planner.add_done_callback(lambda f: f.exception())  # retrieved by plan requests; never "unretrieved"
        for incident in self.cfg.incidents:
            self._schedule(incident, "prepare", 0.0)
            self._schedule(incident, "belief", 0.0)  # status shows the replayed incident's belief
        logger.info("daemon %s serving %s", self.cfg.daemon_id, list(self.cfg.incidents))

    def _follower(self, camera_fov_deg: float) -> Follower:
        flown = FlownTracks(
            self.store, self.incidents, self.cfg.telemetry, self.cfg.limits, camera_fov_deg, self._observed
        )
        return Follower(
            self.cfg.telemetry,
            self.incidents,
            self.app.fleet,
            self.uplink.telemetry,
            self.fleetops.links,
            self.bridge.publish,
            flown,
            self.clock.now_us,
        )

    def _check_owners(self, session: zenoh.Session) -> None:
        if self.app.zenoh.connect:
            threading.Event().wait(0.3)  # let routing learn the other nodes' tokens first
        me = p.daemon_token_key(self.cfg.daemon_id)
        for reply in session.liveliness().get(f"{p.ROOT}/**", timeout=2.0):
            key = str(reply.ok.key_expr) if reply.ok is not None else ""
            parts = key.split("/")
            if key == me:
                raise ServiceStartError(f"a daemon with daemon_id {self.cfg.daemon_id!r} is already running")
            if len(parts) == 4 and parts[2] == "daemon" and parts[1] in self.cfg.incidents:
                raise ServiceStartError(f"incident {parts[1]!r} is already served by daemon {parts[3]!r}")

    def _declare(self) -> None:
        b = self.bridge
        b.token(p.daemon_token_key(self.cfg.daemon_id))
        for incident in self.cfg.incidents:
            b.token(p.owner_token_key(incident, self.cfg.daemon_id))
        b.watch_liveliness(f"{p.ROOT}/*/daemon/*", self._on_owner_token)
        # One subscriber for every input kind: Zenoh delivers one subscriber's samples in order, so inputs are
        # ingested in the order they were put (separate subscribers would be called in any order).
        b.subscribe(f"{p.ROOT}/*/**", self.ingestor.offer)
        b.queryable(f"{p.ROOT}/*/status", self._on_status)
        b.queryable(f"{p.ROOT}/*/plan", self._on_plan)
        b.queryable(f"{p.ROOT}/*/upload", self._on_upload)
        b.queryable(f"{p.ROOT}/*/mission/*", self._on_mission)
        b.queryable(f"{p.ROOT}/*/belief", self._on_belief)

    async def _shutdown(self) -> None:
        logger.info("daemon %s shutting down", self.cfg.daemon_id)
        for timer in self._timers.values():
            timer.cancel()
        self.bridge._closing = True
        await self.scheduler.shutdown(self.cfg.shutdown_timeout_s)
        await self.follower.stop()  # the flown points still pending are stored
        await self.bridge.close(self.cfg.shutdown_timeout_s)
        background = [t for t in self._tasks if t is not self._ingest_task]
        if background:  # e.g. an automatic upload in flight: let it finish within the shutdown timeout
            await asyncio.wait(background, timeout=self.cfg.shutdown_timeout_s)
        for task in list(self._tasks):
            task.cancel()
        await asyncio.gather(*self._tasks, return_exceptions=True)

    def _from_thread(self, fn: Callable[..., Any], *args: Any) -> None:
        """Run ``fn(*args)`` on the event loop from a worker thread; nothing once the loop is gone."""
        try:
            self.loop.call_soon_threadsafe(fn, *args)
        except RuntimeError:  # the loop has closed (a worker outlived the shutdown)
            logger.debug("dropped %s from a worker thread after shutdown", getattr(fn, "__name__", fn))

    # --- displays: read-only views and change notices (the live map, gcs.web) ------------------------------------
    def subscribe(self, listener: Listener) -> Callable[[], None]:
        """Call ``listener`` on the event loop after each change (see :data:`Listener`); returns the unsubscriber.
        Listeners must be quick and must not block: they run on the daemon's loop."""
        self._listeners.append(listener)
        return lambda: self._listeners.remove(listener) if listener in self._listeners else None

    def _notify(self, incident: str, kind: str, details: dict[str, Any]) -> None:
        for listener in list(self._listeners):
            try:
                listener(incident, kind, details)
            except Exception:  # a display's bug must not break the daemon
                logger.exception("change listener failed")

    def _publish_upload(self, key: str, payload: bytes, enc: str, block: bool = True) -> None:
        self.bridge.publish(key, payload, enc, block)
        if key.endswith("/upload/progress"):
            self._notify(p.incident_of(key), "upload", json.loads(payload))

    def _spawn(self, coro: Any) -> asyncio.Task[Any]:
        task = self.loop.create_task(coro)
        self._tasks.add(task)
        task.add_done_callback(self._task_done)
        return task

    def _task_done(self, task: asyncio.Task[Any]) -> None:
        self._tasks.discard(task)
        if not task.cancelled() and task.exception() is not None:
            logger.error("background task failed: %r", task.exception())

    # --- routing ------------------------------------------------------------------------------------------------
    def _on_owner_token(self, sample: zenoh.Sample) -> None:
        parts = str(sample.key_expr).split("/")
        if len(parts) != 4 or parts[3] == self.cfg.daemon_id:
            return
        incident, daemon_id = parts[1], parts[3]
        owners = self.owners.setdefault(incident, set())
        if sample.kind == zenoh.SampleKind.DELETE:
            owners.discard(daemon_id)
        else:
            owners.add(daemon_id)
            if incident in self.incidents:
                logger.error("incident %s is also claimed by daemon %s", incident, daemon_id)

    def route(self, incident: str) -> str:
        """``own``, ``other`` (a live daemon elsewhere owns it) or ``unknown``."""
        if incident in self.incidents:
            return "own"
        return "other" if self.owners.get(incident) else "unknown"

    def _query_incident(self, query: zenoh.Query) -> str | None:
        """The concrete incident a query is for; ``None`` when another daemon answers it; else raises."""
        incident = p.incident_of(str(query.key_expr))
        if not valid_incident(incident):
            raise ServiceError(Code.INVALID_KEY, f"this query needs a concrete incident id, got {incident!r}")
        where = self.route(incident)
        if where == "other":
            return None
        if where == "unknown":
            raise ServiceError(Code.UNKNOWN_INCIDENT, f"no daemon serves incident {incident!r}")
        payload = query.payload
        if payload is not None and len(payload) > self.cfg.limits.max_payload_bytes:
            raise ServiceError(Code.PAYLOAD_TOO_LARGE, f"request payload of {len(payload)} bytes is too large")
        return incident

    # --- status -----------------------------------------------------------------------------------------------
    async def _on_status(self, query: zenoh.Query) -> list[Reply] | None:
        incident = p.incident_of(str(query.key_expr))
        if "*" in incident or "$" in incident:
            targets = [
                i for i in self.cfg.incidents if zenoh.KeyExpr(p.query_key(i, "status")).intersects(query.key_expr)
            ]
        else:
            chosen = self._query_incident(query)
            if chosen is None:
                return None
            targets = [chosen]
        return [
            Reply(p.query_key(i, "status"), p.dumps(self.status(i)), f"{p.ENC_JSON};{p.SCHEMA_STATUS}") for i in targets
        ]

    def status(self, incident: str) -> dict[str, Any]:
        switches = {
            "auto_plan": self.cfg.auto_plan, "auto_upload": self.cfg.auto_upload, "auto_replan": self.cfg.auto_replan,
        }  # fmt: skip
        belief = self.beliefs.get(incident)
        return {
            **status_document(
                self.cfg.daemon_id,
                incident,
                self.incidents,
                self.scheduler,
                self.app.fleet,
                self.progress,
                switches,
                self.fleetops.links(),
                self.app.scenario.wind,
            ),
            "belief": None if belief is None else belief.summary(),
        }

    def battery_fraction(self, incident: str, uav_id: str) -> float | None:
        """The vehicle's remaining battery (0-1) as its telemetry last reported it over a live link; ``None``
        (not followed, link down, no battery reading) plans it on a full battery, as after a swap."""
        state = self.follower.states(incident).get(uav_id)
        if state is None or state.get("link") != "up":
            return None
        value = state.get("battery_fraction")
        return float(value) if isinstance(value, int | float) else None

    # --- followed vehicles ---------------------------------------------------------------------------------------
    def vehicle_states(self, incident: str) -> dict[str, dict[str, Any]]:
        """The latest ``sar.vehicle_state.v1`` state of each followed vehicle of ``incident``, by uav_id (a copy;
        empty before the first look, or with ``[service.telemetry] follow`` off). See ``docs/api.md``."""
        return self.follower.states(incident)

    # --- plan ---------------------------------------------------------------------------------------------------
    async def _on_plan(self, query: zenoh.Query) -> list[Reply] | None:
        incident = self._query_incident(query)
        if incident is None:
            return None
        params = parse_plan_request(
            parameters_of(query), payload_of(query), self.cfg.limits, self.app.planner_seed, self.app.planner_method
        )
        done = await self.request_plan(incident, params)
        return [Reply(p.query_key(incident, "plan"), done.payload, f"{p.ENC_GEOJSON};{p.SCHEMA_PLAN}")]

    async def request_plan(self, incident: str, params: PlanParams) -> PlanDone:
        """An operator's plan request (over Zenoh or from the map): refused at once, rather than after waiting in
        the queue, when the incident lacks an input or ``at_utc`` is outside the search; else :meth:`submit_plan`."""
        state = self.incidents.states[incident]
        missing = missing_inputs(state, state.vehicles(self.app.fleet))
        if missing:
            raise ServiceError(Code.NOT_READY, f"incident {incident!r} has no {', '.join(missing)} yet")
        plan_time_s(state.lkp, self.app.scenario.timing, params.at_us, self.clock.now_us())  # refuses a bad at_utc
        return await self.submit_plan(incident, params)

    async def submit_plan(
        self, incident: str, params: PlanParams, auto: bool = False, replan: bool = False
    ) -> PlanDone:
        """Queue a plan (``busy`` when the policy refuses it) and wait for it."""
        await asyncio.shield(self._planner)  # loaded before the job is queued: its run uses it
        job = PlanJob(incident, params, new_plan_id(), self.loop.create_future(), auto=auto, replan=replan)
        position = self.scheduler.admit(job, self._run_job)
        self._progress(job, "queued", position=position)
        done: PlanDone = await job.future
        return done

    async def _run_job(self, job: PlanJob) -> PlanDone:
        state = self.incidents.states[job.incident]
        self._progress(job, "running", stage="starting", fraction=0.0)

        def sink(stage: str, fraction: float) -> None:  # planner thread
            self._from_thread(self._progress, job, "running", stage, fraction)

        ctx = PlanContext(
            self.cfg.daemon_id,
            self.assembler,
            self.store,
            self._planner_for(job),
            self.scheduler.stop_event,
            self.app.evaluation.detection,
            self.clock.now_us,
        )
        throttle = ProgressThrottle(sink, self.cfg.progress_interval_s)
        try:
            done: PlanDone = await self.loop.run_in_executor(
                self.scheduler.executor, run_plan, ctx, job, state, throttle
            )
        except ServiceError as err:
            self._progress(job, "failed", **err.body())
            raise
        except Exception as exc:
            logger.exception("plan %s failed", job.plan_id)
            failure = ServiceError(Code.PLANNING_FAILED, f"{type(exc).__name__}: {exc}")
            self._progress(job, "failed", **failure.body())
            raise failure from exc
        self.incidents.add_plan(done.record)
        if done.belief is not None:
            self.plan_beliefs[job.incident] = done.belief
        self._progress(job, "done", risk_pct_of_no_uav=done.record.summary["risk_pct_of_no_uav"])
        if job.auto and self.cfg.auto_upload:
            self._spawn(self._auto_upload(job.incident, job.plan_id))
        return done

    def _planner_for(self, job: PlanJob) -> Planner:
        if not job.replan or self._replan_factory is None:
            return self._planner.result()
        if self._replan_planner is None:
            self._replan_planner = self._replan_factory()  # torch is loaded by now: instant
        return self._replan_planner

    def _progress(
        self, job: PlanJob, state: str, stage: str | None = None, fraction: float | None = None, **extra: Any
    ) -> None:
        body: dict[str, Any] = {
            "incident": job.incident,
            "plan_id": job.plan_id,
            "request_id": job.params.request_id,
            "auto": job.auto,
            "state": state,
        }
        if stage is not None:
            body.update(stage=stage, fraction=fraction)
            self.progress[job.incident] = {"stage": stage, "fraction": fraction}
        body.update(extra)
        self.bridge.publish(
            p.progress_key(job.incident), p.dumps(body), f"{p.ENC_JSON};{p.SCHEMA_PROGRESS}", block=state != "running"
        )
        self._notify(job.incident, "plan", body)

    # --- upload and missions ------------------------------------------------------------------------------------
    async def _on_upload(self, query: zenoh.Query) -> list[Reply] | None:
        incident = self._query_incident(query)
        if incident is None:
            return None
        params = parse_upload_request(parameters_of(query), payload_of(query))
        plan_id, results = await self.upload(incident, params.plan_id, params.uav_ids)
        body = {"incident": incident, "plan_id": plan_id, "request_id": params.request_id, "results": results}
        failed = sorted(u for u, r in results.items() if not r.get("ok"))
        if failed:
            raise ServiceError(
                Code.UPLOAD_FAILED, f"upload failed for {failed}", None, plan_id=plan_id, results=results
            )
        return [Reply(p.query_key(incident, "upload"), p.dumps(body), f"{p.ENC_JSON};{p.SCHEMA_UPLOAD}")]

    async def upload(self, incident: str, plan_id: str, uav_ids: tuple[str, ...] | None) -> tuple[str, dict[str, Any]]:
        """Convert and upload a stored plan (see :class:`FleetOps`); the plan id and per-vehicle results."""
        return await self.fleetops.upload(incident, plan_id, uav_ids)

    async def _on_mission(self, query: zenoh.Query) -> list[Reply] | None:
        incident = self._query_incident(query)
        if incident is None:
            return None
        uav_id = check_item_id(str(query.key_expr).split("/")[-1], "uav_id")
        plan_ref = parse_plan_ref(parameters_of(query), payload_of(query))
        plan_id, missions, configs = await self.fleetops.missions(incident, plan_ref, (uav_id,))
        body = mission_json(missions[uav_id], configs[uav_id].autopilot, plan_id)
        key = p.query_key(incident, f"mission/{uav_id}")
        return [Reply(key, p.dumps(body), f"{p.ENC_JSON};{p.SCHEMA_MISSION}")]

    # --- reacting to input changes --------------------------------------------------------------------------------
    def _changed(self, incident: str) -> None:
        self._notify(incident, "inputs", {"revision": self.incidents.states[incident].revision})
        self.fleetops.track(incident)  # a vehicle registered there is connected and watched from now on
        self._schedule(incident, "prepare", self.cfg.prepare_debounce_s)
        self._schedule(incident, "belief", self.cfg.prepare_debounce_s)
        if self.cfg.auto_plan:
            self._schedule(incident, "auto_plan", self.cfg.auto_plan_debounce_s)

    def _observed(self, incident: str, kind: str) -> None:
        """A track or clue was stored, or a followed vehicle's sortie ended: refresh the belief soon (which may
        replan, :meth:`_refresh_belief`)."""
        self._observed_kinds.setdefault(incident, set()).add(kind)
        self._schedule(incident, "belief", self.cfg.prepare_debounce_s)

    def _schedule(self, incident: str, what: str, delay_s: float) -> None:
        old = self._timers.pop((incident, what), None)
        if old is not None:
            old.cancel()
        actions = {
            "prepare": self._prepare, "auto_plan": self._auto_plan, "belief": self._refresh_belief,
            "replan": self._auto_replan,
        }  # fmt: skip
        action = actions[what]
        self._timers[(incident, what)] = self.loop.call_later(delay_s, lambda: self._spawn(action(incident)))

    # --- the belief -------------------------------------------------------------------------------------------------
    async def _refresh_belief(self, incident: str) -> None:
        """The belief now (in a worker thread), kept for ``status``; with ``auto_replan``, a replan when a clue
        came or a followed vehicle's sortie ended (at once: the plan computes its own belief, so it does not
        wait for this one), or when the belief moved by more than ``replan_belief_threshold`` since the last
        replan."""
        state = self.incidents.states[incident]
        kinds = self._observed_kinds.pop(incident, set())
        at_s = plan_time_s(state.lkp, self.app.scenario.timing, None, self.clock.now_us())
        if at_s is None or missing_inputs(state, state.vehicles(self.app.fleet)):
            self.beliefs.pop(incident, None)
            return
        now = self.cfg.auto_replan and bool(kinds & {"clues", "sortie_end"})
        if now:
            logger.info("replanning %s: %s", incident, sorted(kinds))
            self._schedule(incident, "replan", 0.0)
        try:
            result = await asyncio.to_thread(self.belief.compute, state, at_s)
        except ServiceError as err:
            logger.info("no belief for %s: %s", incident, err)
            return
        held = self.beliefs.get(incident)
        if held is not None and held.revision > result.revision:
            return  # a refresh of later inputs finished first (this one was slower: e.g. it simulated the walkers)
        self.beliefs[incident] = result
        self._notify(incident, "belief", {"revision": result.revision, "at_utc": result.at_utc})
        vector = result.vector()
        ref = self._belief_ref.setdefault(incident, vector)
        if now:
            self._belief_ref[incident] = vector
        if now or not self.cfg.auto_replan or not kinds:
            return
        moved = total_variation(ref, vector) if len(ref) == len(vector) else 1.0
        if moved > self.cfg.replan_belief_threshold:
            logger.info("replanning %s: %s (belief moved %.3f)", incident, sorted(kinds), moved)
            self._belief_ref[incident] = vector
            self._schedule(incident, "replan", 0.0)

    async def _on_belief(self, query: zenoh.Query) -> list[Reply] | None:
        incident = self._query_incident(query)
        if incident is None:
            return None
        at_us = parse_belief_request(parameters_of(query), payload_of(query))
        state = self.incidents.states[incident]
        held = self.beliefs.get(incident)
        if at_us is None and held is not None and held.revision == state.revision:
            at_s: float | None = held.at_s  # the belief status shows
        else:
            at_s = plan_time_s(state.lkp, self.app.scenario.timing, at_us, self.clock.now_us())
        if at_s is None:
            raise ServiceError(Code.NOT_READY, f"incident {incident!r} has no LKP time_utc: no belief", "lkp")
        missing = missing_inputs(state, state.vehicles(self.app.fleet))
        if missing:
            raise ServiceError(Code.NOT_READY, f"incident {incident!r} has no {', '.join(missing)} yet")
        result = await asyncio.to_thread(self.belief.compute, state, at_s)
        tiff = await asyncio.to_thread(result.geotiff)
        return [Reply(p.query_key(incident, "belief"), tiff, p.ENC_TIFF)]

    async def _auto_replan(self, incident: str) -> None:
        body = {"method": "pos", "time_limit_s": min(self.cfg.replan_time_limit_s, self.cfg.limits.max_time_limit_s)}
        params = parse_plan_request({}, p.dumps(body), self.cfg.limits, self.app.planner_seed, self.app.planner_method)
        try:
            await self.submit_plan(incident, params, auto=True, replan=True)
        except ServiceError as err:
            logger.warning("automatic replan for %s failed: %s", incident, err)

    async def _prepare(self, incident: str) -> None:
        await self._prepare_state(incident)
        self._notify(incident, "prepared", {"revision": self.incidents.prepared[incident].revision})

    async def _prepare_state(self, incident: str) -> None:
        state = self.incidents.states[incident]
        if missing_inputs(state, state.vehicles(self.app.fleet)):
            self.incidents.prepared[incident] = Prepared(state.revision, utc_now(), None)
            return
        try:
            assembly = await asyncio.to_thread(self.assembler.assemble, state)
        except ServiceError as err:
            self.incidents.prepared[incident] = Prepared(state.revision, utc_now(), err.body())
            return
        g, o = assembly.inputs.scenario.grid, assembly.inputs.scenario.origin
        grid = {
            "n_x": g.n_x,
            "n_y": g.n_y,
            "resolution_m": g.resolution_m,
            "origin_lat_deg": o.lat_deg,
            "origin_lon_deg": o.lon_deg,
        }
        self.incidents.prepared[incident] = Prepared(
            state.revision,
            utc_now(),
            None,
            assembly.mosaic.coverage_fraction,
            dict(assembly.mosaic.tile_coverage),
            grid,
            assembly.lost_person_model,
        )

    async def _auto_plan(self, incident: str) -> None:
        state = self.incidents.states[incident]
        if missing_inputs(state, state.vehicles(self.app.fleet)):
            return
        params = parse_plan_request({}, None, self.cfg.limits, self.app.planner_seed, self.app.planner_method)
        try:
            await self.submit_plan(incident, params, auto=True)
        except ServiceError as err:
            logger.warning("automatic plan for %s failed: %s", incident, err)

    async def _auto_upload(self, incident: str, plan_id: str) -> None:
        try:
            await self.upload(incident, plan_id, None)
        except ServiceError as err:
            logger.warning("automatic upload of %s failed: %s", plan_id, err)
            body = {"incident": incident, "plan_id": plan_id, "state": "failed", **err.body()}
            self.bridge.publish(p.upload_progress_key(incident), p.dumps(body), p.ENC_JSON)
