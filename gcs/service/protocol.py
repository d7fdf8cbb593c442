"""The wire contract shared by the daemon and its clients: key expressions, error codes, JSON bodies.

Documented in ``docs/api.md``; change both together. Every key lives under ``sar/<incident>/``, except the
per-daemon liveliness token ``sar/daemon/<daemon_id>``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

from gcs.errors import GcsError
from gcs.jsonsafe import finite

ROOT = "sar"
# Input kinds with an item id in their key expressions, and those without one (one per incident, its item id
# is the kind's name).
ITEM_KINDS = ("sectors", "dem", "nofly", "fleet", "tracks", "clues")
SINGLE_KINDS = ("lkp", "wind")

ENC_JSON = "application/json"
ENC_GEOJSON = "application/geo+json"
ENC_TIFF = "image/tiff"
ENC_GPX = "application/gpx+xml"
SCHEMA_ACK = "sar.ack.v1"
SCHEMA_ERROR = "sar.error.v1"
SCHEMA_PLAN = "sar.plan.v1"
SCHEMA_PROGRESS = "sar.plan_progress.v1"
SCHEMA_STATUS = "sar.status.v1"
SCHEMA_UPLOAD = "sar.upload_result.v1"
SCHEMA_MISSION = "sar.mission.v1"
SCHEMA_VEHICLE_STATE = "sar.vehicle_state.v1"


class Code:
    """``code`` values of error replies and negative acknowledgements."""

    MALFORMED = "malformed"  # not JSON / not decodable at all
    INVALID_GEOJSON = "invalid_geojson"  # wrong GeoJSON structure or geometry type, missing property
    INVALID_VALUE = "invalid_value"  # a value out of range, NaN, of the wrong type
    INVALID_GEOMETRY = "invalid_geometry"  # self-intersecting polygon, entry/exit outside the sector, ...
    OUTSIDE_TERRAIN = "outside_terrain"  # a sector (or point) outside every DEM tile
    INVALID_DEM = "invalid_dem"  # corrupt, truncated or ungeoreferenced GeoTIFF
    PAYLOAD_TOO_LARGE = "payload_too_large"
    UNKNOWN_INCIDENT = "unknown_incident"
    INVALID_KEY = "invalid_key"  # an id chunk that is not a valid identifier, or a wildcard incident
    INVALID_REQUEST = "invalid_request"  # bad selector parameters or request JSON
    LIMIT_EXCEEDED = "limit_exceeded"  # too many items of a kind, grid too large
    UNKNOWN_PLAN = "unknown_plan"
    UNKNOWN_UAV = "unknown_uav"
    NOT_READY = "not_ready"  # the incident lacks an input planning needs
    BUSY = "busy"  # a plan is running and the queue is full (or the policy is "reject")
    PLANNING_FAILED = "planning_failed"
    CONVERSION_FAILED = "conversion_failed"
    UPLOAD_FAILED = "upload_failed"
    UNAVAILABLE = "unavailable"  # a part of the daemon that is not installed (e.g. fleet upload)
    SHUTTING_DOWN = "shutting_down"
    INTERNAL = "internal"


class ServiceError(GcsError):
    """A request or input the daemon refuses; becomes ``reply_err`` / a negative ack ``{code, message, field?}``."""

    def __init__(self, code: str, message: str, field: str | None = None, **extra: Any) -> None:
        self.code = code
        self.message = message
        self.field = field
        self.extra = extra
        super().__init__(f"{code}: {message}" + (f" (field {field})" if field else ""))

    def body(self, **context: Any) -> dict[str, Any]:
        out: dict[str, Any] = {"code": self.code, "message": self.message}
        if self.field:
            out["field"] = self.field
        out.update(self.extra)
        out.update({k: v for k, v in context.items() if v is not None})
        return out


@dataclass(frozen=True, slots=True)
class InputKey:
    """A decoded input key ``sar/<incident>/<kind>[/<item_id>]``; ``item_id`` is the kind (``"lkp"``,
    ``"wind"``) for the kinds without one."""

    incident: str
    kind: str
    item_id: str


def input_key(incident: str, kind: str, item_id: str | None = None) -> str:
    return f"{ROOT}/{incident}/{kind}" if kind in SINGLE_KINDS else f"{ROOT}/{incident}/{kind}/{item_id}"


def ack_key(incident: str, kind: str, item_id: str) -> str:
    """Where the acknowledgement of a put on an input key is published."""
    return f"{ROOT}/{incident}/ack/{kind}" if kind in SINGLE_KINDS else f"{ROOT}/{incident}/ack/{kind}/{item_id}"


def parse_input_key(key: str) -> InputKey | None:
    """Decode ``key``; ``None`` for keys that are not input keys."""
    parts = key.split("/")
    if len(parts) == 3 and parts[0] == ROOT and parts[2] in SINGLE_KINDS:
        return InputKey(parts[1], parts[2], parts[2])
    if len(parts) == 4 and parts[0] == ROOT and parts[2] in ITEM_KINDS:
        return InputKey(parts[1], parts[2], parts[3])
    return None


def incident_of(key: str) -> str:
    """The incident chunk of ``sar/<incident>/...`` (may be a wildcard in a query)."""
    parts = key.split("/")
    return parts[1] if len(parts) > 1 else ""


def query_key(incident: str, name: str) -> str:
    """``plan``, ``upload``, ``status`` or ``mission/<uav_id>``."""
    return f"{ROOT}/{incident}/{name}"


def progress_key(incident: str) -> str:
    return f"{ROOT}/{incident}/plan/progress"


def upload_progress_key(incident: str) -> str:
    return f"{ROOT}/{incident}/upload/progress"


def vehicle_state_key(incident: str, uav_id: str) -> str:
    """Where the daemon publishes a followed vehicle's state (``gcs.service.follow``)."""
    return f"{ROOT}/{incident}/vehicle/{uav_id}/state"


def daemon_token_key(daemon_id: str) -> str:
    return f"{ROOT}/daemon/{daemon_id}"


def owner_token_key(incident: str, daemon_id: str) -> str:
    """Liveliness token: ``incident`` is served by ``daemon_id``."""
    return f"{ROOT}/{incident}/daemon/{daemon_id}"


def dumps(obj: Any) -> bytes:
    """Compact JSON; NaN and infinity are replaced by ``null`` (JSON has neither)."""
    return json.dumps(finite(obj), separators=(",", ":"), allow_nan=False).encode()


def loads_object(payload: bytes, what: str) -> dict[str, Any]:
    """Parse ``payload`` as a JSON object or raise ``ServiceError(malformed)`` naming ``what``."""
    try:
        doc = json.loads(payload.decode("utf-8"), parse_constant=_reject_constant)
    except UnicodeDecodeError:
        raise ServiceError(Code.MALFORMED, f"{what} is not UTF-8 text") from None
    except (json.JSONDecodeError, ValueError) as err:
        raise ServiceError(Code.MALFORMED, f"{what} is not valid JSON: {err}") from None
    if not isinstance(doc, dict):
        raise ServiceError(Code.MALFORMED, f"{what} must be a JSON object, got {type(doc).__name__}")
    return doc


def _reject_constant(name: str) -> None:
    raise ValueError(f"{name} is not a JSON number")
