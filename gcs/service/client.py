"""A synchronous Zenoh client of the daemon (what ``sar-gcs request`` and ``sar-gcs put`` use).

Puts are acknowledged: the client subscribes to ``sar/<incident>/ack/**`` once, sends each put with a fresh
request id as its attachment, and waits for the acknowledgement that echoes it. Queries collect every reply:
an ``ok`` reply wins; otherwise the most specific error (``unknown_incident`` from daemons that do not own
the incident ranks last) is raised as :class:`RequestError`.
"""

from __future__ import annotations

import json
import threading
import time
import uuid
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import zenoh

from gcs.config.network import ClientConfig
from gcs.errors import GcsError
from gcs.service import protocol as p
from gcs.service.bridge import encoding
from gcs.service.tracks import is_gpx
from gcs.service.zsession import client_session_config, open_session

PUT_ENCODINGS = {
    "sectors": p.ENC_GEOJSON,
    "nofly": p.ENC_GEOJSON,
    "lkp": p.ENC_GEOJSON,
    "wind": p.ENC_JSON,
    "fleet": p.ENC_JSON,
    "dem": p.ENC_TIFF,
    "tracks": p.ENC_GEOJSON,  # GPX bytes go as application/gpx+xml (put_many)
    "clues": p.ENC_GEOJSON,
}


class RequestError(GcsError):
    """The daemon refused a request or an input (``code``, ``message``, ``field`` from its error body)."""

    def __init__(self, body: dict[str, Any]) -> None:
        self.body = body
        self.code = str(body.get("code", "unknown"))
        self.field = body.get("field")
        field = f" (field {self.field})" if self.field else ""
        super().__init__(f"[{self.code}] {body.get('message', '')}{field}")


class NoReplyError(GcsError):
    """Nobody answered in time: no daemon, no route (access control), or a timeout."""


@dataclass(frozen=True, slots=True)
class PutItem:
    kind: str
    item_id: str
    payload: bytes


def _put_encoding(item: PutItem) -> str:
    if item.kind == "tracks" and is_gpx(item.payload):
        return p.ENC_GPX
    return PUT_ENCODINGS[item.kind]


class _AckWaiter:
    """Collects acknowledgements by request id (filled from a Zenoh callback: no blocking, no Zenoh calls)."""

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._acks: dict[str, dict[str, Any]] = {}

    def __call__(self, sample: zenoh.Sample) -> None:
        try:
            body = json.loads(sample.payload.to_bytes())
        except ValueError:
            return
        request_id = body.get("request_id") if isinstance(body, dict) else None
        if isinstance(request_id, str):
            with self._cond:
                self._acks[request_id] = body
                self._cond.notify_all()

    def wait(self, request_ids: Sequence[str], timeout_s: float) -> dict[str, dict[str, Any]]:
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while not all(r in self._acks for r in request_ids):
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                self._cond.wait(left)
            return {r: self._acks.pop(r) for r in request_ids if r in self._acks}


class Client:
    """A session bound to one incident. Use as a context manager; see the module docstring."""

    def __init__(self, session: zenoh.Session, incident: str, timeout_s: float, ack_timeout_s: float) -> None:
        self.session = session
        self.incident = incident
        self.timeout_s = timeout_s
        self.ack_timeout_s = ack_timeout_s
        self._acks = _AckWaiter()
        self._ack_sub = session.declare_subscriber(f"{p.ROOT}/{incident}/ack/**", self._acks)

    @classmethod
    def open(
        cls,
        config: ClientConfig,
        incident: str | None = None,
        connect: Sequence[str] | None = None,
        zenoh_config_file: str | None = None,
    ) -> Client:
        session = open_session(client_session_config(config, connect, zenoh_config_file), "client")
        return cls(session, incident or config.incident, config.timeout_s, config.ack_timeout_s)

    def close(self) -> None:
        self._ack_sub.undeclare()
        self.session.close()

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def wait_for_daemon(self, timeout_s: float = 10.0, owner: bool = False) -> str | None:
        """Block until a daemon is live: the id of the one serving the incident, ``None`` when only others are
        (they answer ``unknown_incident``); with ``owner``, wait for the incident's own daemon."""
        deadline = time.monotonic() + timeout_s
        while True:
            live = [str(r.ok.key_expr) for r in self.session.liveliness().get(f"{p.ROOT}/**", timeout=1.0) if r.ok]
            prefix = f"{p.ROOT}/{self.incident}/daemon/"
            owners = [k[len(prefix) :] for k in live if k.startswith(prefix)]
            if owners:
                return owners[0]
            if not owner and any(k.startswith(f"{p.ROOT}/daemon/") for k in live):
                return None
            if time.monotonic() > deadline:
                what = f"serving incident {self.incident!r}" if owner else "(sar/daemon/*)"
                raise NoReplyError(f"no sar-gcs daemon {what} appeared within {timeout_s} s")
            time.sleep(0.05)

    # --- inputs -------------------------------------------------------------------------------------------------
    def put(self, kind: str, item_id: str, payload: bytes) -> dict[str, Any]:
        """Put one input and return its positive acknowledgement (or raise :class:`RequestError`)."""
        return self.put_many([PutItem(kind, item_id, payload)])[0]

    def put_many(self, items: Iterable[PutItem], raise_on_error: bool = True) -> list[dict[str, Any]]:
        """Put every item, then wait for all acknowledgements (in input order)."""
        sent = []
        for item in items:
            request_id = uuid.uuid4().hex
            key = p.input_key(self.incident, item.kind, item.item_id)
            self.session.put(
                key,
                item.payload,
                encoding=encoding(_put_encoding(item)),
                attachment=request_id,
                congestion_control=zenoh.CongestionControl.BLOCK,
            )
            sent.append((request_id, key))
        return self._collect(sent, raise_on_error)

    def delete(self, kind: str, item_id: str) -> dict[str, Any]:
        request_id = uuid.uuid4().hex
        key = p.input_key(self.incident, kind, item_id)
        self.session.delete(key, attachment=request_id)
        return self._collect([(request_id, key)], True)[0]

    def _collect(self, sent: list[tuple[str, str]], raise_on_error: bool) -> list[dict[str, Any]]:
        acks = self._acks.wait([r for r, _ in sent], self.ack_timeout_s + 0.01 * len(sent))
        missing = [key for r, key in sent if r not in acks]
        if missing:
            raise NoReplyError(
                f"no acknowledgement for {missing[:3]}{'...' if len(missing) > 3 else ''} within "
                f"{self.ack_timeout_s} s (is a daemon serving incident {self.incident!r}?)"
            )
        out = [acks[r] for r, _ in sent]
        if raise_on_error:
            for ack in out:
                if not ack.get("ok"):
                    raise RequestError(ack)
        return out

    # --- queries ------------------------------------------------------------------------------------------------
    def request(
        self,
        name: str,
        parameters: dict[str, Any] | None = None,
        body: dict[str, Any] | None = None,
        timeout_s: float | None = None,
    ) -> zenoh.Sample:
        """Query ``sar/<incident>/<name>``; the winning reply sample (see the module docstring)."""
        selector = p.query_key(self.incident, name)
        if parameters:
            selector += "?" + ";".join(f"{k}={v}" for k, v in parameters.items() if v is not None)
        request_id = uuid.uuid4().hex
        payload = p.dumps({**(body or {}), "request_id": request_id})
        timeout = self.timeout_s if timeout_s is None else timeout_s
        replies = list(
            self.session.get(
                selector, payload=payload, attachment=request_id, timeout=timeout, encoding=encoding(p.ENC_JSON)
            )
        )
        return _winner(replies, selector, timeout)

    def status(self) -> dict[str, Any]:
        return _json(self.request("status"))

    def plan(self, timeout_s: float | None = None, **fields: Any) -> dict[str, Any]:
        """Plan with ``fields`` (``uav_ids``, ``budget_m``, ``seed``, ``time_limit_s``, ``method``); the document."""
        limit = float(fields.get("time_limit_s") or 0.0)
        body = {k: v for k, v in fields.items() if v is not None}
        return _json(self.request("plan", body=body, timeout_s=timeout_s or self.timeout_s + limit))

    def upload(
        self, plan_id: str, uav_ids: Sequence[str] | None = None, timeout_s: float | None = None
    ) -> dict[str, Any]:
        body: dict[str, Any] = {"plan_id": plan_id}
        if uav_ids is not None:
            body["uav_ids"] = list(uav_ids)
        return _json(self.request("upload", body=body, timeout_s=timeout_s))

    def mission(self, uav_id: str, plan_id: str = "latest") -> dict[str, Any]:
        return _json(self.request(f"mission/{uav_id}", body={"plan_id": plan_id}))


def _json(sample: zenoh.Sample) -> dict[str, Any]:
    doc = json.loads(sample.payload.to_bytes())
    if not isinstance(doc, dict):
        raise NoReplyError(f"reply on {sample.key_expr} is not a JSON object")
    return doc


def _winner(replies: list[zenoh.Reply], selector: str, timeout_s: float) -> zenoh.Sample:
    errors = []
    for reply in replies:
        if reply.ok is not None:
            return reply.ok
        if reply.err is not None:
            try:
                body = json.loads(reply.err.payload.to_bytes())
            except ValueError:
                body = {"code": "unknown", "message": reply.err.payload.to_string()}
            errors.append(body if isinstance(body, dict) else {"code": "unknown", "message": str(body)})
    if errors:
        errors.sort(key=lambda b: b.get("code") == p.Code.UNKNOWN_INCIDENT)
        raise RequestError(errors[0])
    raise NoReplyError(
        f"no reply to {selector} within {timeout_s:g} s (no daemon serves it, or this identity may not call it)"
    )
