"""The ``status`` reply: everything the daemon holds for one incident, from memory (no disk access)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from gcs.config.fleet import VehicleConfig
from gcs.service.incident import IncidentState, missing_inputs
from gcs.service.intake import FleetInput, limits_json
from gcs.service.jobs import PlanJob, PlanScheduler
from gcs.service.registry import Incidents
from gcs.service.store import StoredUpload, utc_now
from gcs.service.times import format_utc
from gcs.service.tracks import ClueInput, TrackInput
from gcs.uplink.links import LinkState
from planner.flight import Wind


def status_document(
    daemon_id: str,
    incident: str,
    incidents: Incidents,
    scheduler: PlanScheduler,
    configured_fleet: tuple[VehicleConfig, ...],
    progress: dict[str, dict[str, Any]],
    switches: dict[str, bool],
    links: Mapping[int, LinkState] | None = None,
    default_wind: Wind | None = None,
) -> dict[str, Any]:
    """``links``: the fleet's heartbeat view, by system id (``Uplink.links``); ``default_wind``: the
    configured wind (``[scenario] wind_*``), which an incident without a ``wind`` put plans with."""
    state = incidents.states[incident]
    links = links or {}
    vehicles = state.vehicles(configured_fleet)
    prepared = incidents.prepared.get(incident)
    fresh = prepared is not None and prepared.revision == state.revision
    coverage = prepared.tile_coverage if prepared is not None else {}
    missing = missing_inputs(state, vehicles)
    problem = prepared.problem if prepared is not None and fresh else None
    return {
        "incident": incident,
        "daemon_id": daemon_id,
        "at_utc": utc_now(),
        "revision": state.revision,
        "ready": not missing and fresh and problem is None,
        "missing": missing,
        "problem": problem,
        "terrain": _terrain(prepared) if prepared is not None else None,
        "sectors": [_sector(state, s_id) for s_id in sorted(state.sectors)],
        "tiles": [_tile(state, t_id, coverage.get(t_id)) for t_id in sorted(state.tiles)],
        "nofly": [
            {"zone_id": z.zone_id, "centre": list(z.centre_lonlat), "radius_m": z.radius_m}
            for _, z in sorted(state.nofly.items())
        ],
        "lkp": None
        if state.lkp is None
        else {
            "position": list(state.lkp.lonlat),
            "subject_category": state.lkp.subject_category,
            "search_start_s": state.lkp.search_start_s,
        },
        "wind": _wind(state, default_wind or Wind()),
        "counts": {
            "sectors": len(state.sectors),
            "tiles": len(state.tiles),
            "nofly": len(state.nofly),
            "fleet": len(vehicles),
            "tracks": len(state.tracks),
            "clues": len(state.clues),
        },  # fmt: skip
        "tracks": [_track(state, t) for _, t in sorted(state.tracks.items())],
        "clues": [_clue(state, c) for _, c in sorted(state.clues.items())],
        "fleet": [
            _vehicle(v, uav_id in state.fleet, incidents.uploads[incident].get(uav_id), links.get(v.vehicle.system_id))
            for uav_id, v in vehicles.items()
        ],
        "plans": [
            {"plan_id": p.plan_id, "created_utc": p.created_utc, "inputs_revision": p.revision, **p.summary}
            for p in incidents.plans[incident]
        ],
        "planning": _planning(scheduler.running(incident), scheduler.queued(incident), progress.get(incident)),
        **switches,
    }


def _terrain(prepared: Any) -> dict[str, Any]:
    return {
        "revision": prepared.revision,
        "coverage_fraction": prepared.coverage_fraction,
        "grid": prepared.grid,
        "lost_person_model": prepared.lost_person_model,
        "at_utc": prepared.at_utc,
    }


def _sector(state: IncidentState, sector_id: str) -> dict[str, Any]:
    s = state.sectors[sector_id]
    return {
        "sector_id": s.sector_id,
        "title": s.title,
        "status": s.status,
        "active": s.active,
        "searcher_count": s.searcher_count,
        "searcher_speed_m_s": s.searcher_speed_m_s,
        "bounds_lonlat": list(s.bounds_lonlat()),
        "entry": list(s.entry_lonlat),
        "exit": list(s.exit_lonlat),
        "updated_utc": state.updated_utc.get(f"sectors/{sector_id}"),
    }


def _tile(state: IncidentState, tile_id: str, area_coverage: float | None) -> dict[str, Any]:
    t = state.tiles[tile_id]
    return {
        "tile_id": t.tile_id,
        "crs": t.crs,
        "width": t.width,
        "height": t.height,
        "resolution": list(t.resolution),
        "bounds_lonlat": list(t.bounds_lonlat),
        "valid_fraction": t.valid_fraction,
        "area_coverage_fraction": area_coverage,
        "vertical_datum": t.vertical_datum,
        "bytes": t.size_bytes,
        "updated_utc": state.updated_utc.get(f"dem/{tile_id}"),
    }


def _track(state: IncidentState, t: TrackInput) -> dict[str, Any]:
    return {
        "track_id": t.track_id,
        "kind": t.kind,
        "vertices": len(t.vertices),
        "first_utc": t.first_utc,
        "last_utc": t.last_utc,
        "detection": dict(t.detection),
        "updated_utc": state.updated_utc.get(f"tracks/{t.track_id}"),
    }


def _clue(state: IncidentState, c: ClueInput) -> dict[str, Any]:
    return {
        "clue_id": c.clue_id,
        "kind": c.kind,
        "position": list(c.lonlat),
        "time_utc": format_utc(c.time_us),
        "confidence": c.confidence,
        "sigma_m": c.sigma_m,
        "updated_utc": state.updated_utc.get(f"clues/{c.clue_id}"),
    }


def _wind(state: IncidentState, default: Wind) -> dict[str, Any]:
    if state.wind is None:
        return {"speed_m_s": default.speed_m_s, "from_deg": default.from_deg, "source": "config", "updated_utc": None}
    return {
        "speed_m_s": state.wind.speed_m_s,
        "from_deg": state.wind.from_deg,
        "source": "put",
        "updated_utc": state.updated_utc.get("wind/wind"),
    }


def _vehicle(v: FleetInput, registered: bool, upload: StoredUpload | None, heard: LinkState | None) -> dict[str, Any]:
    c = v.vehicle
    return {
        "uav_id": c.uav_id,
        "autopilot": c.autopilot,
        "connection_url": c.connection_url,
        "system_id": c.system_id,
        "speed_m_s": c.speed_m_s,
        "endurance_s": c.endurance_s,
        "limits": limits_json(c.limits),
        "launch": list(v.launch_lonlat) if v.launch_lonlat else None,
        "recovery": list(v.recovery_lonlat) if v.recovery_lonlat else None,
        "source": "registered" if registered else "config",
        "link": _link(upload, heard),
    }


def _link(upload: StoredUpload | None, heard: LinkState | None) -> dict[str, Any]:
    """``state`` from the heartbeats once any was heard, else from the last upload; the last upload's fields
    whenever there is one; ``heartbeat`` and ``heartbeat_age_s`` always."""
    link: dict[str, Any] = {"state": "unknown", "source": None}
    if upload is not None:
        connected = upload.ok or bool(upload.result.get("connected"))
        link = {
            "state": "up" if connected else "down",
            "source": "last upload",
            "at_utc": upload.at_utc,
            "plan_id": upload.plan_id,
            "upload_ok": upload.ok,
            "message": upload.result.get("message", ""),
        }
    if heard is None or heard.heartbeat_age_s is None:
        link.update(heartbeat="never", heartbeat_age_s=None)
        return link
    link.update(
        state="up" if heard.connected else "down",
        source="heartbeat",
        heartbeat="connected" if heard.connected else "lost",
        heartbeat_age_s=round(heard.heartbeat_age_s, 3),
    )
    return link


def _planning(running: PlanJob | None, queued: list[PlanJob], progress: dict[str, Any] | None) -> dict[str, Any]:
    def job(j: PlanJob) -> dict[str, Any]:
        return {"plan_id": j.plan_id, "request_id": j.params.request_id, "auto": j.auto}

    return {
        "running": None if running is None else {**job(running), **(progress or {})},
        "queued": [job(j) for j in queued],
    }
