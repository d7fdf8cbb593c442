"""The incident as GeoJSON layers for the page: what the daemon holds (sectors, no-fly zones, LKP, tracks,
clues, vehicles) and the latest plan (UAV paths with their altitude, the anticipated searcher paths).

Every feature has ``properties.layer``: ``sector``, ``nofly``, ``lkp``, ``track``, ``clue``, ``vehicle``,
``uav_path`` or ``searcher_path`` (``docs/web.md``). The plan's features are read from the store once per plan
(:class:`PlanLayers`, in a thread); the rest comes from memory.
"""

from __future__ import annotations

import asyncio
from typing import Any

from gcs.service.daemon import Daemon
from gcs.service.incident import IncidentState
from gcs.service.tracks import format_utc
from gcs.web.sources import vehicle_states

UAV_VERTEX_STRIDE = 4  # plan vertices are ~5 m apart; every 4th (~20 m) is plenty on a map
VEHICLE_KEYS = ("uav_id", "autopilot", "link", "position_source", "telemetry")


def _feature(geometry: dict[str, Any], layer: str, **props: Any) -> dict[str, Any]:
    return {"type": "Feature", "geometry": geometry, "properties": {"layer": layer, **props}}


def _point(lonlat: Any) -> dict[str, Any]:
    return {"type": "Point", "coordinates": list(lonlat)}


def input_features(state: IncidentState) -> list[dict[str, Any]]:
    """Sectors, no-fly zones, the LKP, tracks and clues as the daemon holds them now."""
    out = []
    for s in sorted(state.sectors.values(), key=lambda s: s.sector_id):
        ring = [list(p) for p in s.ring_lonlat]
        if ring and ring[0] != ring[-1]:
            ring.append(ring[0])
        out.append(
            _feature(
                {"type": "Polygon", "coordinates": [ring]},
                "sector",
                sector_id=s.sector_id,
                title=s.title,
                status=s.status,
                active=s.active,
                searcher_count=s.searcher_count,
                entry=list(s.entry_lonlat),
                exit=list(s.exit_lonlat),
            )
        )
    for z in sorted(state.nofly.values(), key=lambda z: z.zone_id):
        out.append(_feature(_point(z.centre_lonlat), "nofly", zone_id=z.zone_id, radius_m=z.radius_m))
    if state.lkp is not None:
        out.append(_feature(_point(state.lkp.lonlat), "lkp", subject_category=state.lkp.subject_category))
    for t in sorted(state.tracks.values(), key=lambda t: t.track_id):
        coords = [[lon, lat] for _, lon, lat, _ in t.vertices]
        geometry = {"type": "LineString", "coordinates": coords} if len(coords) > 1 else _point(coords[0])
        out.append(_feature(geometry, "track", track_id=t.track_id, kind=t.kind, last_utc=t.last_utc))
    for c in sorted(state.clues.values(), key=lambda c: c.clue_id):
        out.append(_feature(_point(c.lonlat), "clue", clue_id=c.clue_id, kind=c.kind, time_utc=format_utc(c.time_us)))
    return out


def vehicle_features(vehicles: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The vehicles the daemon knows a position of, with their link state."""
    return [
        _feature(_point(v["position"]), "vehicle", **{k: v[k] for k in VEHICLE_KEYS})
        for v in vehicles
        if v["position"] is not None
    ]


def plan_features(document: dict[str, Any]) -> list[dict[str, Any]]:
    """A stored plan's UAV paths (thinned, with their AGL altitude per vertex) and anticipated searcher paths."""
    out = []
    for f in document.get("features", []):
        props = f.get("properties", {})
        if props.get("kind") == "uav_path":
            coords = f["geometry"]["coordinates"]
            agl = props.get("alt_agl_m", [])
            keep = list(range(0, len(coords), UAV_VERTEX_STRIDE))
            if keep[-1] != len(coords) - 1:
                keep.append(len(coords) - 1)
            out.append(
                _feature(
                    {"type": "LineString", "coordinates": [coords[i][:2] for i in keep]},
                    "uav_path",
                    uav_id=props.get("uav_id"),
                    alt_agl_m=[agl[i] for i in keep] if len(agl) == len(coords) else [],
                    alt_amsl_m=[coords[i][2] for i in keep] if len(coords[0]) > 2 else [],
                    length_m=props.get("length_m"),
                    speed_m_s=props.get("speed_m_s"),
                    launch_delay_s=props.get("launch_delay_s"),
                    sortie_time_s=props.get("sortie_time_s"),
                    endurance_s=props.get("endurance_s"),
                )
            )
        elif props.get("kind") == "searcher_path":
            out.append(
                _feature(
                    f["geometry"],
                    "searcher_path",
                    searcher_id=props.get("searcher_id"),
                    sector_id=props.get("sector_id"),
                )
            )
    return out


class PlanLayers:
    """The latest plan's features and its document, read from the store in a thread once per plan id."""

    def __init__(self, daemon: Daemon) -> None:
        self.daemon = daemon
        self._cache: dict[str, tuple[dict[str, Any], list[dict[str, Any]]]] = {}

    async def get(self, plan_id: str) -> tuple[dict[str, Any], list[dict[str, Any]]]:
        """``(document, features)`` of a stored plan."""
        cached = self._cache.get(plan_id)
        if cached is None:
            document = await asyncio.to_thread(self.daemon.store.plan_document, plan_id) or {}
            cached = (document, await asyncio.to_thread(plan_features, document))
            self._cache = {plan_id: cached}  # only the latest plan is drawn
        return cached


def plan_summary(daemon: Daemon, incident: str) -> dict[str, Any] | None:
    """The latest stored plan's status summary (``status``'s ``plans`` entry), ``None`` without a plan."""
    plans = daemon.incidents.plans[incident]
    if not plans:
        return None
    p = plans[-1]
    return {"plan_id": p.plan_id, "created_utc": p.created_utc, "inputs_revision": p.revision, **p.summary}


async def layers_document(daemon: Daemon, incident: str, plans: PlanLayers) -> dict[str, Any]:
    """``GET /api/<incident>/layers``: one FeatureCollection of every layer, with the plan summary on top."""
    state = daemon.incidents.states[incident]
    summary = plan_summary(daemon, incident)
    features = input_features(state) + vehicle_features(vehicle_states(daemon, incident))
    if summary is not None:
        features += (await plans.get(summary["plan_id"]))[1]
    return {
        "type": "FeatureCollection",
        "properties": {"incident": incident, "revision": state.revision, "plan": summary},
        "features": features,
    }
