"""The Starlette application of the live map: the page, its GeoJSON/PNG/JSON API and the event stream.

Every handler runs on the daemon's event loop and only reads memory, except what is read from the store or
rendered, which goes to a worker thread and is cached (plans by id, overlays by revision). Routes, payloads and
errors: ``docs/web.md``.
"""

from __future__ import annotations

import asyncio
import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import HTMLResponse, JSONResponse, Response, StreamingResponse
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from gcs.geo.frames import frame_at
from gcs.service.daemon import Daemon
from gcs.service.incident import missing_inputs
from gcs.service.protocol import Code, ServiceError
from gcs.service.requests import parse_plan_request, parse_upload_request
from gcs.web.auth import Operators
from gcs.web.events import EventHub
from gcs.web.layers import PlanLayers, layers_document, plan_summary
from gcs.web.pos_curve import pos_curve
from gcs.web.raster import Overlay, RenderCache, belief_overlay, hillshade_overlay
from gcs.web.sources import belief_grid, vehicle_states
from planner.scenario import GeoOrigin

logger = logging.getLogger(__name__)
STATIC_DIR = Path(__file__).resolve().parent / "static"
VENDOR_FILES = ("vendor/leaflet/leaflet.js", "vendor/leaflet/leaflet.css")
VENDOR_STEP = "make vendor (the Makefile fetches leaflet from npm at build time; make demo and make test run it)"
AREA_KINDS = ("sectors", "dem", "nofly", "lkp", "fleet")  # the inputs that set the planning grid (and hillshade)
STATUS_OF_CODE = {
    Code.INVALID_REQUEST: 400, Code.MALFORMED: 400, Code.INVALID_VALUE: 400, Code.INVALID_KEY: 400,
    Code.UNKNOWN_INCIDENT: 404, Code.UNKNOWN_PLAN: 404, Code.UNKNOWN_UAV: 404,
    Code.NOT_READY: 409, Code.BUSY: 409, Code.LIMIT_EXCEEDED: 413, Code.PAYLOAD_TOO_LARGE: 413,
    Code.UPLOAD_FAILED: 502, Code.SHUTTING_DOWN: 503, Code.UNAVAILABLE: 503,
}  # fmt: skip


def missing_vendor_files(static_dir: Path | None = None) -> list[str]:
    """The map library's files absent from the package (``make vendor`` puts them there)."""
    return [f for f in VENDOR_FILES if not ((static_dir or STATIC_DIR) / f).is_file()]


def error(status: int, code: str, message: str, field_: str | None = None, **extra: Any) -> JSONResponse:
    body = {"code": code, "message": message, "field": field_, **extra}
    return JSONResponse(body, status_code=status)


def service_error(err: ServiceError) -> JSONResponse:
    return JSONResponse(err.body(), status_code=STATUS_OF_CODE.get(err.code, 500))


@dataclass
class WebState:
    """What the routes share: the daemon, the operators, the event hub and the caches."""

    daemon: Daemon
    operators: Operators
    vehicles_interval_s: float
    hub: EventHub = field(default_factory=EventHub)
    plans: PlanLayers | None = None
    overlays: RenderCache = field(default_factory=RenderCache)
    curves: dict[str, dict[str, Any] | None] = field(default_factory=dict)  # POS curves by plan id
    _warming: set[asyncio.Future[None]] = field(default_factory=set)

    def __post_init__(self) -> None:
        self.plans = PlanLayers(self.daemon)

    def on_change(self, incident: str, kind: str, details: dict[str, Any]) -> None:
        """The daemon's change notice (event loop): push it to the pages, and render what changed ahead of them."""
        self.hub.notice(incident, kind, details)
        if kind == "prepared" or (kind == "plan" and details.get("state") == "done"):
            task = asyncio.ensure_future(self.warm(incident))
            self._warming.add(task)
            task.add_done_callback(self._warming.discard)

    async def warm(self, incident: str) -> None:
        """Render the overlays and the POS curve into the caches, so the next page load finds them ready."""
        try:
            await hillshade(self, incident)
            await belief(self, incident)
            await pos_of(self, incident)
        except Exception:  # only a head start: a page asking later sees the error itself
            logger.exception("web: pre-rendering for %s failed", incident)

    def incident(self, request: Request) -> str:
        incident = str(request.path_params["incident"])
        if incident not in self.daemon.incidents:
            raise ServiceError(Code.UNKNOWN_INCIDENT, f"this daemon serves no incident {incident!r}", "incident")
        return incident


# --- rendering (worker threads) -------------------------------------------------------------------------------
def _render_hillshade(daemon: Daemon, incident: str) -> Overlay | None:
    """From the incident's assembled DEM mosaic; before it can be assembled, from the latest plan's terrain."""
    state = daemon.incidents.states[incident]
    try:
        assembly = daemon.assembler.assemble(state)
        return hillshade_overlay(assembly.mosaic.terrain, assembly.frame)
    except ServiceError as err:
        plans = daemon.incidents.plans[incident]
        if not plans:
            logger.info("no hillshade for %s yet: %s", incident, err.message)
            return None
        terrain = daemon.store.plan_terrain(plans[-1].plan_id)
        document = daemon.store.plan_document(plans[-1].plan_id) or {}
        props = document.get("properties", {})
        if terrain is None or "origin_lat_deg" not in props:
            return None
        return hillshade_overlay(terrain, frame_at(GeoOrigin(props["origin_lat_deg"], props["origin_lon_deg"])))


def _area_key(daemon: Daemon, incident: str) -> str:
    state = daemon.incidents.states[incident]
    stamps = sorted((k, v) for k, v in state.updated_utc.items() if k.split("/")[0] in AREA_KINDS)
    plans = daemon.incidents.plans[incident]
    # before the inputs can be assembled the hillshade comes from the latest plan's terrain
    fallback = plans[-1].plan_id if plans and missing_inputs(state, state.vehicles(daemon.app.fleet)) else ""
    return f"{state.tiles_revision}:{hash(tuple(stamps))}:{len(stamps)}:{fallback}"


async def hillshade(web: WebState, incident: str) -> Overlay | None:
    key = ("hillshade", incident, _area_key(web.daemon, incident))
    return await web.overlays.get(key, lambda: _render_hillshade(web.daemon, incident))


async def belief(web: WebState, incident: str) -> Overlay | None:
    grid = belief_grid(web.daemon, incident)
    if grid is None:
        return None
    return await web.overlays.get(("belief", incident, grid.revision), lambda: belief_overlay(grid))


# --- routes -----------------------------------------------------------------------------------------------------
async def index(request: Request) -> Response:
    missing = missing_vendor_files()
    if missing:
        logger.error("web: the map library is missing (%s): run %s", ", ".join(missing), VENDOR_STEP)
        text = (
            f"<h1>sar-gcs map: the map library is missing</h1><p>Not found in the package: {', '.join(missing)}.</p>"
            f"<p>Run <code>{VENDOR_STEP}</code> and restart <code>sar-gcs serve</code>.</p>"
        )
        return HTMLResponse(text, status_code=500)
    web: WebState = request.app.state.web
    page = (STATIC_DIR / "index.html").read_text()
    served = ",".join(web.daemon.incidents.states)  # ids are key chunks: no quotes or markup in them
    page = page.replace('<script data-incidents="">', f'<script data-incidents="{served}">', 1)
    return HTMLResponse(page.replace('data-ready="false"', f'data-ready="false" data-incidents="{served}"', 1))


async def incidents(request: Request) -> Response:
    web: WebState = request.app.state.web
    return JSONResponse({"incidents": list(web.daemon.incidents.states), "daemon_id": web.daemon.cfg.daemon_id})


async def layers(request: Request) -> Response:
    web: WebState = request.app.state.web
    incident = web.incident(request)
    assert web.plans is not None
    return JSONResponse(await layers_document(web.daemon, incident, web.plans), media_type="application/geo+json")


def _overlay_json(overlay: Overlay | None, url: str, key: str, why: str) -> dict[str, Any]:
    if overlay is None:
        return {"available": False, "note": why}
    return {"available": True, "url": f"{url}?v={key}", "bounds": overlay.bounds, "legend": overlay.legend}


async def overlays(request: Request) -> Response:
    """Where the two image overlays are (bounds) and what they show (legend), or why they are absent."""
    web: WebState = request.app.state.web
    incident = web.incident(request)
    shade = await hillshade(web, incident)
    heat = await belief(web, incident)
    grid = belief_grid(web.daemon, incident)
    base = f"/api/{incident}"
    return JSONResponse(
        {
            "hillshade": _overlay_json(shade, f"{base}/hillshade.png", _area_key(web.daemon, incident), "no DEM yet"),
            "belief": _overlay_json(
                heat, f"{base}/belief.png", grid.revision if grid else "", "no belief yet: the daemon has made no plan"
            ),
        }
    )


async def png(request: Request) -> Response:
    web: WebState = request.app.state.web
    incident = web.incident(request)
    which = request.url.path.rsplit("/", 1)[-1]
    overlay = await (hillshade(web, incident) if which == "hillshade.png" else belief(web, incident))
    if overlay is None:
        return error(404, "not_ready", f"no {which[:-4]} for incident {incident!r} yet")
    return Response(overlay.png, media_type="image/png", headers={"Cache-Control": "max-age=3600"})


async def pos_of(web: WebState, incident: str) -> dict[str, Any]:
    """The latest plan's POS curve (cached by plan id), or why there is none."""
    summary = plan_summary(web.daemon, incident)
    grid = belief_grid(web.daemon, incident)
    if summary is None or grid is None or not grid.revision.endswith(summary["plan_id"]):
        return {"available": False, "note": "no plan with its belief in this daemon run yet"}
    assert web.plans is not None
    plan_id = summary["plan_id"]
    if plan_id not in web.curves:
        document, _ = await web.plans.get(plan_id)
        detection = web.daemon.app.planner.pos.detection
        web.curves = {plan_id: await asyncio.to_thread(pos_curve, document, grid, detection)}
    curve = web.curves.get(plan_id)
    return {"available": curve is not None, "plan_id": plan_id, **(curve or {"note": "the plan has no UAV path"})}


async def pos(request: Request) -> Response:
    web: WebState = request.app.state.web
    return JSONResponse(await pos_of(web, web.incident(request)))


def state_document(web: WebState, incident: str) -> dict[str, Any]:
    """``GET /api/<incident>/state``: the small, frequently needed part of ``status`` plus the live progress."""
    d = web.daemon
    status = d.status(incident)
    return {
        "incident": incident,
        "revision": status["revision"],
        "ready": status["ready"],
        "missing": status["missing"],
        "problem": status["problem"],
        "planning": status["planning"],
        "plan": plan_summary(d, incident),
        "plan_progress": web.hub.last.get((incident, "plan")),
        "upload_progress": web.hub.last.get((incident, "upload")),
        "vehicles": vehicle_states(d, incident),
        "counts": status["counts"],
        "operator_login": not web.operators.open_ and bool(web.operators.passwords),
        "open_operator": web.operators.open_,
    }


async def state(request: Request) -> Response:
    web: WebState = request.app.state.web
    return JSONResponse(state_document(web, web.incident(request)))


async def events(request: Request) -> Response:
    web: WebState = request.app.state.web
    incident = web.incident(request)
    stream = web.hub.stream(
        incident,
        {"revision": web.daemon.incidents.states[incident].revision},
        lambda: vehicle_states(web.daemon, incident),
        web.vehicles_interval_s,
    )
    headers = {"Cache-Control": "no-cache", "X-Accel-Buffering": "no"}
    return StreamingResponse(stream, media_type="text/event-stream", headers=headers)


async def _operator_body(request: Request, web: WebState) -> tuple[bytes | None, Response | None]:
    """The POST body of an operator action, or the refusal (login, role, content type)."""
    allowed, why = web.operators.check(request.headers.get("authorization"))
    if not allowed:
        status = 403 if web.operators.passwords and "not an operator" in why else 401
        if not web.operators.passwords:
            status = 403
        headers = {} if request.headers.get("x-requested-with") else {"WWW-Authenticate": 'Basic realm="sar-gcs"'}
        refusal = {"code": "unauthorized" if status == 401 else "forbidden", "message": why, "field": None}
        return None, JSONResponse(refusal, status_code=status, headers=headers)
    if request.headers.get("content-type", "").split(";")[0].strip() != "application/json":
        return None, error(415, "malformed", "operator actions take a JSON body (Content-Type: application/json)")
    body = await request.body()
    limit = web.daemon.cfg.limits.max_payload_bytes
    if len(body) > limit:
        return None, error(413, "payload_too_large", f"request body of {len(body)} bytes is too large")
    return (body or None), None


async def post_plan(request: Request) -> Response:
    """Plan now (``sar/<incident>/plan``'s fields in the JSON body); replies when the plan is stored."""
    web: WebState = request.app.state.web
    incident = web.incident(request)
    body, refused = await _operator_body(request, web)
    if refused is not None:
        return refused
    d = web.daemon
    params = parse_plan_request({}, body, d.cfg.limits, d.app.planner_seed, d.app.planner_method)
    done = await d.request_plan(incident, params)
    logger.info("web: plan %s for %s requested from the page", done.record.plan_id, incident)
    return JSONResponse({"incident": incident, "plan_id": done.record.plan_id, **done.record.summary})


async def post_upload(request: Request) -> Response:
    """Upload a stored plan (``{"plan_id": "latest" | "p…", "uav_ids"?}``); per-vehicle results."""
    web: WebState = request.app.state.web
    incident = web.incident(request)
    body, refused = await _operator_body(request, web)
    if refused is not None:
        return refused
    params = parse_upload_request({}, body or b'{"plan_id": "latest"}')
    plan_id, results = await web.daemon.upload(incident, params.plan_id, params.uav_ids)
    reply = {"incident": incident, "plan_id": plan_id, "results": results}
    failed = sorted(u for u, r in results.items() if not r.get("ok"))
    if failed:
        return error(502, Code.UPLOAD_FAILED, f"upload failed for {failed}", None, plan_id=plan_id, results=results)
    return JSONResponse(reply)


async def on_service_error(request: Request, exc: Exception) -> Response:
    assert isinstance(exc, ServiceError)
    return service_error(exc)


def build_app(web: WebState) -> Starlette:
    routes = [
        Route("/", index),
        Route("/api/incidents", incidents),
        Route("/api/{incident}/layers", layers),
        Route("/api/{incident}/overlays", overlays),
        Route("/api/{incident}/hillshade.png", png),
        Route("/api/{incident}/belief.png", png),
        Route("/api/{incident}/pos", pos),
        Route("/api/{incident}/state", state),
        Route("/api/{incident}/events", events),
        Route("/api/{incident}/plan", post_plan, methods=["POST"]),
        Route("/api/{incident}/upload", post_upload, methods=["POST"]),
        Mount("/static", StaticFiles(directory=STATIC_DIR), name="static"),
    ]
    app = Starlette(routes=routes, exception_handlers={ServiceError: on_service_error})
    app.state.web = web
    return app
