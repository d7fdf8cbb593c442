"""Flown tracks: what each followed vehicle actually flew, recorded as ``uav`` tracks of its incidents.

A sortie is an armed period: when a vehicle arms, a new track ``flown-<uav_id>-<n>`` starts in each incident the
vehicle belongs to (``n``: one more than the highest held for it there, so a restart never extends an old
sortie); it gets a point (``[lon, lat, alt_amsl_m]`` at the daemon's UTC time) at most every
``[service.telemetry] track_interval_s`` and only once the vehicle has moved ``track_min_move_m`` (3-D) from the
last point; it ends when the vehicle disarms. Points are stored in batches, every ``track_flush_interval_s``, at
the sortie's end and at shutdown, exactly as a put on ``sar/<incident>/tracks/<track_id>`` would store them
(:func:`gcs.service.tracks.merge_tracks` with the held track, the canonical payload, a new revision, the
in-memory state), so they are replayed, shown in ``status`` and read by the belief like any track. Like tracks
put over Zenoh they do not make the daemon prepare or plan again. The detection is the vehicle's camera:
``[uav] camera_fov_deg`` (registrations carry no camera of their own).
"""

from __future__ import annotations

import asyncio
import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from gcs.config.service import LimitsConfig, TelemetryConfig
from gcs.service.registry import Incidents
from gcs.service.store import Store
from gcs.service.tracks import TrackInput, Vertex, merge_tracks, track_payload
from gcs.uplink.telemetry import VehicleTelemetry

logger = logging.getLogger(__name__)

EARTH_RADIUS_M = 6_371_000.0
TRACK_PREFIX = "flown"


def flown_track_id(uav_id: str, sortie: int) -> str:
    return f"{TRACK_PREFIX}-{uav_id}-{sortie}"


def next_sortie(uav_id: str, held_track_ids: Mapping[str, object]) -> int:
    """One more than the highest sortie number held for ``uav_id`` (1 when none)."""
    prefix = f"{TRACK_PREFIX}-{uav_id}-"
    numbers = [int(t[len(prefix) :]) for t in held_track_ids if t.startswith(prefix) and t[len(prefix) :].isdigit()]
    return max(numbers, default=0) + 1


def distance_m(a: Vertex, b: Vertex) -> float:
    """3-D distance between two vertices (equirectangular; a missing altitude counts as equal)."""
    _, lon_a, lat_a, alt_a = a
    _, lon_b, lat_b, alt_b = b
    north_m = math.radians(lat_b - lat_a) * EARTH_RADIUS_M
    east_m = math.radians(lon_b - lon_a) * EARTH_RADIUS_M * math.cos(math.radians(lat_a))
    up_m = (alt_b - alt_a) if alt_a is not None and alt_b is not None else 0.0
    return math.sqrt(north_m * north_m + east_m * east_m + up_m * up_m)


@dataclass(slots=True)
class Sortie:
    """One vehicle's open sortie in one incident: its track id, the last point taken, the points not stored yet."""

    track_id: str
    last: Vertex | None = None
    pending: list[Vertex] = field(default_factory=list)


class FlownTracks:
    """The open sorties of every followed vehicle, per incident, and their batched storage (on the daemon loop)."""

    def __init__(
        self,
        store: Store,
        incidents: Incidents,
        cfg: TelemetryConfig,
        limits: LimitsConfig,
        camera_fov_deg: float,
        on_observed: Callable[[str, str], None] | None = None,
    ) -> None:
        """``on_observed(incident, kind)``: told on the loop after points were stored (``"tracks"``) and when a
        sortie ended (``"sortie_end"``), as a track put over Zenoh is (the belief follows what was flown)."""
        self.store = store
        self.on_observed = on_observed
        self.incidents = incidents
        self.cfg = cfg
        self.limits = limits
        self.detection = {"camera_fov_deg": camera_fov_deg}
        self.open: dict[tuple[str, str], Sortie] = {}  # (incident, uav_id) -> its sortie
        self._lock = asyncio.Lock()  # one batch stored at a time

    def track_of(self, incident: str, uav_id: str) -> str | None:
        sortie = self.open.get((incident, uav_id))
        return sortie.track_id if sortie is not None else None

    async def observe(self, incident: str, uav_id: str, t: VehicleTelemetry, time_us: int) -> None:
        """One look at the vehicle: start, extend or end its sortie in ``incident``."""
        key = (incident, uav_id)
        sortie = self.open.get(key)
        if not t.armed:
            if sortie is not None:
                del self.open[key]
                await self._store(incident, sortie)
                logger.info("sortie %s of %s ended (%s)", sortie.track_id, uav_id, incident)
                if self.on_observed is not None:
                    self.on_observed(incident, "sortie_end")
            return
        if sortie is None:
            sortie = self.open[key] = Sortie(flown_track_id(uav_id, next_sortie(uav_id, self._held(incident))))
            logger.info("sortie %s of %s started (%s)", sortie.track_id, uav_id, incident)
        if t.lat_deg is None or t.lon_deg is None:
            return
        point: Vertex = (time_us, t.lon_deg, t.lat_deg, t.alt_amsl_m)
        last = sortie.last
        due = last is None or time_us - last[0] >= self.cfg.track_interval_s * 1e6
        if last is None or (due and distance_m(last, point) >= self.cfg.track_min_move_m):
            sortie.last = point
            sortie.pending.append(point)

    def _held(self, incident: str) -> Mapping[str, object]:
        state = self.incidents.states.get(incident)
        return state.tracks if state is not None else {}

    async def flush(self) -> None:
        """Store every open sortie's pending points (one batch each)."""
        for (incident, _uav_id), sortie in list(self.open.items()):
            await self._store(incident, sortie)

    async def close(self) -> None:
        """At shutdown: store what is pending; the sorties end (a restart starts new ones)."""
        await self.flush()
        self.open.clear()

    async def _store(self, incident: str, sortie: Sortie) -> None:
        if not sortie.pending:
            return
        points, sortie.pending = sortie.pending, []
        async with self._lock:
            state = self.incidents.states.get(incident)
            if state is None:
                return
            held = state.tracks.get(sortie.track_id)
            if held is None and state.count("tracks") >= self.limits.max_items_per_kind:
                logger.warning("flown track %s not stored: %s holds the most tracks", sortie.track_id, incident)
                return
            new = TrackInput(sortie.track_id, "uav", tuple(points), dict(self.detection))
            record = merge_tracks(held, new) if held is not None else new
            stored = await asyncio.to_thread(
                self.store.put_input, incident, "tracks", sortie.track_id, track_payload(record)
            )
            current = self.incidents.states[incident]
            self.incidents.states[incident] = current.with_input(
                "tracks", sortie.track_id, record, stored.revision, stored.updated_utc
            )
        logger.debug("stored %d points of %s/%s", len(points), incident, sortie.track_id)
        if self.on_observed is not None:
            self.on_observed(incident, "tracks")
