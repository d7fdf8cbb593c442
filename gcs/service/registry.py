"""The daemon's in-memory view of its incidents, rebuilt from the store at startup (event loop only).

Stored inputs are parsed again through the same intake functions that accepted them, so the state after a
restart is exactly what was acknowledged before it.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field, replace
from typing import Any

from gcs.service.incident import IncidentState, Record
from gcs.service.intake import IntakeRules, parse_vector_input
from gcs.service.protocol import ServiceError
from gcs.service.store import Store, StoredPlan, StoredUpload
from gcs.service.tiles import parse_tile
from gcs.service.tracks import parse_clue, parse_track

logger = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class Prepared:
    """Outcome of the background assembly of an incident's latest inputs (readiness and DEM coverage)."""

    revision: int
    at_utc: str
    problem: dict[str, Any] | None
    coverage_fraction: float | None = None
    tile_coverage: dict[str, float] = field(default_factory=dict)
    grid: dict[str, Any] | None = None
    lost_person_model: str | None = None


@dataclass(slots=True)
class Incidents:
    """States, plan summaries, last uploads and preparation results of the owned incidents."""

    states: dict[str, IncidentState]
    plans: dict[str, list[StoredPlan]]
    uploads: dict[str, dict[str, StoredUpload]]
    prepared: dict[str, Prepared] = field(default_factory=dict)

    def __contains__(self, incident: str) -> bool:
        return incident in self.states

    def add_plan(self, plan: StoredPlan) -> None:
        self.plans[plan.incident].append(plan)

    def find_plan(self, incident: str, plan_id: str) -> StoredPlan | None:
        plans = self.plans[incident]
        if plan_id == "latest":
            return plans[-1] if plans else None
        return next((p for p in plans if p.plan_id == plan_id), None)


def parse_record(kind: str, item_id: str, payload: bytes, rules: IntakeRules, encoding: str | None = None) -> Record:
    """Any input kind's payload -> its record (raises :class:`ServiceError`); ``encoding``: the put's (a track
    put as ``application/gpx+xml`` is read as GPX)."""
    if kind == "dem":
        return parse_tile(item_id, payload, rules.max_dem_pixels, rules.default_datum)
    if kind == "tracks":
        return parse_track(item_id, payload, rules.tracks, encoding)
    if kind == "clues":
        return parse_clue(item_id, payload, rules.tracks)
    return parse_vector_input(kind, item_id, payload, rules)


def load_incidents(store: Store, incidents: tuple[str, ...], rules: IntakeRules) -> Incidents:
    states, plans, uploads = {}, {}, {}
    for incident in incidents:
        state = IncidentState(incident)
        for item in store.inputs(incident):
            try:
                record = parse_record(item.kind, item.item_id, item.payload, rules)
            except ServiceError as err:  # accepted by an older version, refused now: keep it stored, say so
                logger.error("stored %s/%s/%s no longer parses, not loaded: %s", incident, item.kind, item.item_id, err)
                continue
            state = state.with_input(item.kind, item.item_id, record, item.revision, item.updated_utc)
        revision = store.revision(incident)
        tiles_revision = max((item.revision for item in store.inputs(incident) if item.kind == "dem"), default=0)
        states[incident] = _with_revisions(state, revision, tiles_revision)
        plans[incident] = store.plans(incident)
        uploads[incident] = {u.uav_id: u for u in store.last_uploads(incident)}
        logger.info(
            "incident %s: %d sectors, %d tiles, %d no-fly zones, %d vehicles, %d tracks, %d clues, lkp %s, wind %s, "
            "%d plans (revision %d)",
            incident,
            len(state.sectors),
            len(state.tiles),
            len(state.nofly),
            len(state.fleet),
            len(state.tracks),
            len(state.clues),
            "yes" if state.lkp else "no",
            "yes" if state.wind else "config",
            len(plans[incident]),
            revision,
        )
    return Incidents(states, plans, uploads)


def _with_revisions(state: IncidentState, revision: int, tiles_revision: int) -> IncidentState:
    return replace(state, revision=revision, tiles_revision=tiles_revision)
