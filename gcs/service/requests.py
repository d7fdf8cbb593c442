"""Decoding of query requests (``plan``, ``upload``, ``mission/<uav_id>``): selector parameters and/or a JSON
payload. Selector parameters override payload fields of the same name. Unknown names are errors, so a typo
never silently falls back to a default."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from gcs.config.reader import check_identifier
from gcs.config.service import LimitsConfig
from gcs.errors import ConfigError
from gcs.planning.types import PlanRequest
from gcs.service.protocol import Code, ServiceError, loads_object
from gcs.service.times import format_utc, parse_time


@dataclass(frozen=True, slots=True)
class PlanParams:
    """A decoded ``plan`` query: the planner's request (its defaults filled in) and the query's own fields.

    ``seed_given``: whether the query named a seed (else the request has the daemon's ``[planner] seed``, and
    the echo in the plan shows ``null``, as the query had it). ``at_us``: the plan time the query named
    (``at_utc``, microseconds since the epoch), ``None`` for the default (now, when the LKP has a time)."""

    request: PlanRequest
    request_id: str | None = None
    seed_given: bool = True
    at_us: int | None = None

    def as_json(self) -> dict[str, Any]:
        """The decoded query, as the plan echoes it (``properties.request``)."""
        r = self.request
        echo: dict[str, Any] = {
            "uav_ids": list(r.uav_ids) if r.uav_ids is not None else None,
            "budget_m": r.budget_m,
            "seed": r.seed if self.seed_given else None,
            "time_limit_s": r.time_limit_s,
            "method": r.method,
            "request_id": self.request_id,
        }
        if self.at_us is not None:
            echo["at_utc"] = format_utc(self.at_us)
        return echo


@dataclass(frozen=True, slots=True)
class UploadParams:
    plan_id: str
    uav_ids: tuple[str, ...] | None
    request_id: str | None


def _bad(message: str, field: str) -> ServiceError:
    return ServiceError(Code.INVALID_REQUEST, message, field)


def merge_request(parameters: dict[str, str], payload: bytes | None, allowed: set[str]) -> dict[str, Any]:
    """Payload JSON object (if any) updated with selector parameters (``uavs`` is an alias of ``uav_ids``)."""
    body: dict[str, Any] = loads_object(payload, "request payload") if payload else {}
    for name, value in parameters.items():
        if name.startswith("_"):
            continue  # reserved for Zenoh itself (e.g. _anyke)
        body["uav_ids" if name == "uavs" else name] = value
    unknown = sorted(set(body) - allowed)
    if unknown:
        raise _bad(f"unknown request field {unknown[0]!r} (known: {sorted(allowed)})", unknown[0])
    return body


def _uav_ids(value: Any) -> tuple[str, ...] | None:
    if value is None:
        return None
    items = [v.strip() for v in value.split(",") if v.strip()] if isinstance(value, str) else value
    if not isinstance(items, list) or not items or not all(isinstance(v, str) for v in items):
        raise _bad(f"must be a non-empty list of vehicle ids (or 'a,b' in the selector), got {value!r}", "uav_ids")
    if len(set(items)) != len(items):
        raise _bad(f"vehicle ids must be unique, got {items}", "uav_ids")
    return tuple(items)


def _float(value: Any, field: str) -> float:
    try:
        number = float(value) if isinstance(value, str) else value
    except ValueError:
        raise _bad(f"must be a number, got {value!r}", field) from None
    if isinstance(number, bool) or not isinstance(number, int | float) or not math.isfinite(number):
        raise _bad(f"must be a finite number, got {value!r}", field)
    return float(number)


def _int(value: Any, field: str) -> int:
    try:
        number = int(value) if isinstance(value, str) else value
    except ValueError:
        raise _bad(f"must be an integer, got {value!r}", field) from None
    if isinstance(number, bool) or not isinstance(number, int) or number < 0:
        raise _bad(f"must be an integer >= 0, got {value!r}", field)
    return number


def _request_id(value: Any) -> str | None:
    if value is None:
        return None
    if not isinstance(value, str) or not 0 < len(value) <= 128:
        raise _bad(f"must be a string of 1-128 characters, got {value!r}", "request_id")
    return value


_PLAN_FIELDS = {"uav_ids", "budget_m", "seed", "time_limit_s", "method", "request_id", "at_utc"}


def parse_plan_request(
    parameters: dict[str, str],
    payload: bytes | None,
    limits: LimitsConfig,
    default_seed: int,
    default_method: str,
) -> PlanParams:
    """The query's fields, checked; the planner's request with ``default_seed`` and ``default_method``
    (``[planner] seed`` and ``method``) unless the query names them. The planner's own request validation
    (e.g. an unknown ``method``) is an ``invalid_request`` too."""
    body = merge_request(parameters, payload, _PLAN_FIELDS)
    budget = None if body.get("budget_m") is None else _float(body["budget_m"], "budget_m")
    if budget is not None and budget <= 0:
        raise _bad(f"must be > 0 m, got {budget} m", "budget_m")
    time_limit = None if body.get("time_limit_s") is None else _float(body["time_limit_s"], "time_limit_s")
    if time_limit is not None and not 0 < time_limit <= limits.max_time_limit_s:
        raise _bad(f"must be in (0, {limits.max_time_limit_s}] s, got {time_limit} s", "time_limit_s")
    method = body.get("method", default_method)
    if not isinstance(method, str) or not method:
        raise _bad(f"must be a planner method name, got {method!r}", "method")
    uav_ids = _uav_ids(body.get("uav_ids"))
    seed = None if body.get("seed") is None else _int(body["seed"], "seed")
    request_id = _request_id(body.get("request_id"))
    at_us = None if body.get("at_utc") is None else parse_time(body["at_utc"], "at_utc", Code.INVALID_REQUEST)
    try:
        request = PlanRequest(uav_ids, budget, default_seed if seed is None else seed, time_limit, method)
    except ConfigError as err:
        raise ServiceError(Code.INVALID_REQUEST, str(err).split(": ", 1)[-1], err.key or None) from None
    return PlanParams(request, request_id, seed_given=seed is not None, at_us=at_us)


def parse_upload_request(parameters: dict[str, str], payload: bytes | None) -> UploadParams:
    body = merge_request(parameters, payload, {"plan_id", "uav_ids", "request_id"})
    plan_id = body.get("plan_id")
    if not isinstance(plan_id, str) or not plan_id:
        raise _bad("upload needs plan_id (a stored plan's id, or 'latest')", "plan_id")
    return UploadParams(plan_id, _uav_ids(body.get("uav_ids")), _request_id(body.get("request_id")))


def parse_belief_request(parameters: dict[str, str], payload: bytes | None) -> int | None:
    """The ``at_utc`` of a ``belief`` request (microseconds since the epoch), ``None`` when not given."""
    body = merge_request(parameters, payload, {"at_utc", "request_id"})
    _request_id(body.get("request_id"))
    return None if body.get("at_utc") is None else parse_time(body["at_utc"], "at_utc", Code.INVALID_REQUEST)


def parse_plan_ref(parameters: dict[str, str], payload: bytes | None) -> str:
    """The ``plan_id`` of a ``mission/<uav_id>`` request (``latest`` when not given)."""
    body = merge_request(parameters, payload, {"plan_id", "request_id"})
    plan_id = body.get("plan_id", "latest")
    if not isinstance(plan_id, str) or not plan_id:
        raise _bad(f"must be a plan id or 'latest', got {plan_id!r}", "plan_id")
    return plan_id


def check_item_id(item_id: str, what: str) -> str:
    """An id taken from a key chunk must be a valid identifier (letters, digits, ``_ . : -``)."""
    try:
        return check_identifier(item_id, what)
    except ConfigError as err:
        raise ServiceError(Code.INVALID_KEY, str(err).split(": ", 1)[-1], what) from None


def valid_incident(incident: str) -> bool:
    """Whether ``incident`` is a concrete incident id (no wildcard, a valid identifier)."""
    try:
        check_identifier(incident, "incident")
    except ConfigError:
        return False
    return True
