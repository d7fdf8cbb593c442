"""Ingest of puts and deletes on ``sar/<incident>/{sectors,dem,nofly,fleet,tracks,clues}/<id>`` and
``sar/<incident>/{lkp,wind}``.

Samples are processed one at a time, in arrival order, off the Zenoh threads. Each is validated (parsing in
a worker thread, so a large DEM tile never stalls the event loop), committed to SQLite, applied to the
in-memory state, and only then acknowledged on ``sar/<incident>/ack/<kind>/<id>`` (``.../ack/lkp``,
``.../ack/wind``) with ``{"ok": true, ...}``. A refused input is acknowledged with
``{"ok": false, code, message, field?}`` and leaves the store and the state untouched. The put's attachment
(the client's request id) is echoed. A put on a held track extends it: the union is what is stored (and
replayed), in the canonical GeoJSON of :func:`gcs.service.tracks.track_payload`.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable
from typing import Any

import zenoh

from gcs.config.service import ServiceConfig
from gcs.service.bridge import ZenohBridge, request_id_of
from gcs.service.incident import IncidentState, sector_outside_tiles
from gcs.service.intake import IntakeRules, SectorInput
from gcs.service.protocol import ENC_JSON, SCHEMA_ACK, Code, InputKey, ServiceError, ack_key, dumps, parse_input_key
from gcs.service.registry import Incidents, parse_record
from gcs.service.requests import check_item_id, valid_incident
from gcs.service.store import Store
from gcs.service.tracks import TrackInput, merge_tracks, track_payload

logger = logging.getLogger(__name__)
# What happened (GPS tracks, clues) does not re-prepare the incident (the planning area does not depend on it):
# it updates the belief (``on_observed``), which replans only with ``service.auto_replan``.
OBSERVATION_KINDS = frozenset({"tracks", "clues"})

Route = Callable[[str], str]  # incident -> "own" | "other" | "unknown"


class Ingestor:
    """The ingest queue and its single consumer task."""

    def __init__(
        self,
        service: ServiceConfig,
        store: Store,
        incidents: Incidents,
        bridge: ZenohBridge,
        route: Route,
        rules: IntakeRules,
        on_change: Callable[[str], None],
        on_observed: Callable[[str, str], None] | None = None,
    ) -> None:
        self.service = service
        self.limits = service.limits
        self.store = store
        self.incidents = incidents
        self.bridge = bridge
        self.route = route
        self.rules = rules
        self.on_change = on_change
        self.on_observed = on_observed
        self.queue: asyncio.Queue[zenoh.Sample] = asyncio.Queue(maxsize=service.limits.ingest_queue_depth)

    def offer(self, sample: zenoh.Sample) -> None:
        """Subscriber handler (on the loop): queue an input sample, or refuse it at once when the queue is full."""
        if parse_input_key(str(sample.key_expr)) is None:
            return  # e.g. this daemon's own plan/progress publications, which the wildcard also matches
        try:
            self.queue.put_nowait(sample)
        except asyncio.QueueFull:
            key = parse_input_key(str(sample.key_expr))
            if key is not None and self.route(key.incident) == "own":
                err = ServiceError(Code.BUSY, f"ingest queue full ({self.limits.ingest_queue_depth} puts waiting)")
                self._ack(key, request_id_of(sample.attachment), error=err)

    async def run(self) -> None:
        while True:
            sample = await self.queue.get()
            try:
                await self.process(sample)
            except Exception:  # never let one input stop ingest
                logger.exception("ingest of %s failed", sample.key_expr)

    async def process(self, sample: zenoh.Sample) -> None:
        key = parse_input_key(str(sample.key_expr))
        if key is None:
            return
        if not valid_incident(key.incident):  # e.g. a put on sar/*/lkp: there is no concrete key to ack on
            logger.warning("ignored a put on %s: the incident must be a concrete id", sample.key_expr)
            return
        request_id = request_id_of(sample.attachment)
        where = self.route(key.incident)
        if where == "other":
            return  # another daemon owns it and acknowledges it
        try:
            if where == "unknown":
                raise ServiceError(Code.UNKNOWN_INCIDENT, f"no daemon serves incident {key.incident!r}")
            check_item_id(key.item_id, f"{key.kind} id")
            if sample.kind == zenoh.SampleKind.DELETE:
                extra = await self._delete(key)
            else:
                extra = await self._put(key, sample)
        except ServiceError as err:
            logger.info("refused %s: %s", sample.key_expr, err)
            self._ack(key, request_id, error=err)
            return
        self._ack(key, request_id, extra=extra)
        if key.kind not in OBSERVATION_KINDS:
            self.on_change(key.incident)
        elif self.on_observed is not None:
            self.on_observed(key.incident, key.kind)

    async def _put(self, key: InputKey, sample: zenoh.Sample) -> dict[str, Any]:
        size = len(sample.payload)
        if size > self.limits.max_payload_bytes:
            raise ServiceError(
                Code.PAYLOAD_TOO_LARGE,
                f"payload of {size} bytes exceeds service.limits.max_payload_bytes = {self.limits.max_payload_bytes}",
            )
        state = self.incidents.states[key.incident]
        if not state.has(key.kind, key.item_id) and state.count(key.kind) >= self.limits.max_items_per_kind:
            raise ServiceError(
                Code.LIMIT_EXCEEDED, f"incident already holds {state.count(key.kind)} {key.kind} (the limit)"
            )
        payload = sample.payload.to_bytes()
        enc = str(sample.encoding) if sample.encoding is not None else None
        record = await asyncio.to_thread(parse_record, key.kind, key.item_id, payload, self.rules, enc)
        extra: dict[str, Any] = {}
        if isinstance(record, TrackInput):
            held = state.tracks.get(key.item_id)
            record = merge_tracks(held, record) if held is not None else record
            extra = {
                "vertices": len(record.vertices),
                "added": len(record.vertices) - (len(held.vertices) if held else 0),
            }
            stored_payload = track_payload(record)
        else:
            stored_payload = payload
        if isinstance(record, SectorInput) and sector_outside_tiles(record, state.tiles):
            raise ServiceError(
                Code.OUTSIDE_TERRAIN,
                f"sector {key.item_id!r} lies outside every DEM tile ({len(state.tiles)} held)",
                "geometry.coordinates",
            )
        stored = await asyncio.to_thread(self.store.put_input, key.incident, key.kind, key.item_id, stored_payload)
        current = self.incidents.states[key.incident]
        new: IncidentState = current.with_input(key.kind, key.item_id, record, stored.revision, stored.updated_utc)
        self.incidents.states[key.incident] = new
        logger.info("stored %s/%s/%s (revision %d)", key.incident, key.kind, key.item_id, stored.revision)
        return {"revision": stored.revision, "bytes": len(payload), **extra}

    async def _delete(self, key: InputKey) -> dict[str, Any]:
        revision = await asyncio.to_thread(self.store.delete_input, key.incident, key.kind, key.item_id)
        if revision is None:
            return {"deleted": False, "revision": self.incidents.states[key.incident].revision}
        current = self.incidents.states[key.incident]
        self.incidents.states[key.incident] = current.without(key.kind, key.item_id, revision)
        logger.info("deleted %s/%s/%s (revision %d)", key.incident, key.kind, key.item_id, revision)
        return {"deleted": True, "revision": revision}

    def _ack(
        self,
        key: InputKey,
        request_id: str | None,
        extra: dict[str, Any] | None = None,
        error: ServiceError | None = None,
    ) -> None:
        body: dict[str, Any] = {"incident": key.incident, "kind": key.kind, "id": key.item_id}
        if request_id is not None:
            body["request_id"] = request_id
        if error is None:
            body.update({"ok": True, **(extra or {})})
        else:
            body.update({"ok": False, **error.body()})
        self.bridge.publish(ack_key(key.incident, key.kind, key.item_id), dumps(body), f"{ENC_JSON};{SCHEMA_ACK}")
