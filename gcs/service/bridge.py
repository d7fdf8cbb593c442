"""The Zenoh <-> asyncio bridge of the daemon.

Zenoh runs callbacks on its own threads; they must neither block nor call Zenoh. Every callback here only
hands its sample or query to the event loop (``loop.call_soon_threadsafe``). On the loop, a query handler
coroutine returns the replies (or ``None`` to stay silent, e.g. for another daemon's incident); a
:class:`ServiceError` becomes ``reply_err`` with the JSON body ``{code, message, field?}``, and any other
exception becomes ``reply_err`` with code ``internal`` and is logged. Every query is finalised (dropped)
in a ``finally``, so a client's ``get`` ends as soon as the daemon is done with it.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from typing import Any

import zenoh

from gcs.service.protocol import ENC_JSON, SCHEMA_ERROR, Code, ServiceError, dumps

logger = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class Reply:
    """One successful reply: on ``key`` (concrete, never a wildcard), ``payload`` with ``encoding``."""

    key: str
    payload: bytes
    encoding: str


QueryHandler = Callable[[zenoh.Query], Awaitable[list[Reply] | None]]
SampleHandler = Callable[[zenoh.Sample], None]


def encoding(name: str) -> zenoh.Encoding:
    """``"application/json;sar.ack.v1"`` -> the Zenoh encoding with that schema."""
    mime, _, schema = name.partition(";")
    enc = zenoh.Encoding(mime)
    return enc.with_schema(schema) if schema else enc


def error_payload(err: ServiceError, **context: Any) -> bytes:
    return dumps(err.body(**context))


def parameters_of(query: zenoh.Query) -> dict[str, str]:
    """The selector parameters of ``query`` as a plain dict."""
    pairs: Any = query.parameters  # iterates as (name, value) pairs; the stubs say otherwise
    return {str(k): str(v) for k, v in pairs}


def payload_of(query: zenoh.Query) -> bytes | None:
    return query.payload.to_bytes() if query.payload is not None else None


def request_id_of(attachment: zenoh.ZBytes | None) -> str | None:
    """The client's request id travels as the (UTF-8) attachment of a put or get."""
    if attachment is None:
        return None
    try:
        text = attachment.to_string()
    except (UnicodeDecodeError, ValueError):
        return None
    return text[:128] or None


class ZenohBridge:
    """Declares subscribers, queryables and liveliness on one session and runs their handlers on ``loop``."""

    def __init__(self, session: zenoh.Session, loop: asyncio.AbstractEventLoop) -> None:
        self.session = session
        self.loop = loop
        self._declared: list[Any] = []
        self._tasks: set[asyncio.Task[None]] = set()
        self._closing = False
        self._closed = False

    def subscribe(self, key: str, handler: SampleHandler) -> None:
        loop = self.loop

        def on_sample(sample: zenoh.Sample) -> None:  # Zenoh thread: hand over, nothing else
            loop.call_soon_threadsafe(handler, sample)

        self._declared.append(self.session.declare_subscriber(key, on_sample))

    def queryable(self, key: str, handler: QueryHandler) -> None:
        loop = self.loop

        def on_query(query: zenoh.Query) -> None:  # Zenoh thread: hand over, nothing else
            loop.call_soon_threadsafe(self._spawn, handler, query)

        self._declared.append(self.session.declare_queryable(key, on_query))

    def token(self, key: str) -> None:
        self._declared.append(self.session.liveliness().declare_token(key))

    def watch_liveliness(self, key: str, handler: SampleHandler) -> None:
        loop = self.loop

        def on_sample(sample: zenoh.Sample) -> None:
            loop.call_soon_threadsafe(handler, sample)

        self._declared.append(self.session.liveliness().declare_subscriber(key, on_sample, history=True))

    def publish(self, key: str, payload: bytes, enc: str, block: bool = True) -> None:
        """Put ``payload`` on ``key``; ``block`` for what must arrive (acks), else telemetry-style (progress).
        After :meth:`close` (late progress from a worker thread) publications are dropped."""
        if self._closed:
            logger.debug("dropped a publication on %s after close", key)
            return
        congestion = zenoh.CongestionControl.BLOCK if block else zenoh.CongestionControl.DROP
        try:
            self.session.put(key, payload, encoding=encoding(enc), congestion_control=congestion)
        except zenoh.ZError as err:
            logger.warning("could not publish on %s: %s", key, err)

    def _spawn(self, handler: QueryHandler, query: zenoh.Query) -> None:
        if self._closing:
            _finish_error(query, ServiceError(Code.SHUTTING_DOWN, "the daemon is shutting down"))
            return
        task = self.loop.create_task(self._answer(handler, query))
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    async def _answer(self, handler: QueryHandler, query: zenoh.Query) -> None:
        try:
            replies = await handler(query)
            for r in replies or ():
                query.reply(r.key, r.payload, encoding=encoding(r.encoding))
        except ServiceError as err:
            logger.info("query %s refused: %s", query.selector, err)
            query.reply_err(error_payload(err), encoding=encoding(f"{ENC_JSON};{SCHEMA_ERROR}"))
        except asyncio.CancelledError:
            query.reply_err(
                error_payload(ServiceError(Code.SHUTTING_DOWN, "the daemon is shutting down")),
                encoding=encoding(f"{ENC_JSON};{SCHEMA_ERROR}"),
            )
            raise
        except Exception as exc:  # the boundary: a bug must not leave the client hanging
            logger.exception("query %s failed", query.selector)
            internal = ServiceError(Code.INTERNAL, f"internal error: {type(exc).__name__}: {exc}")
            query.reply_err(error_payload(internal), encoding=encoding(f"{ENC_JSON};{SCHEMA_ERROR}"))
        finally:
            query.drop()

    async def close(self, timeout_s: float) -> None:
        """Stop accepting queries, let running handlers finish (cancel them after ``timeout_s``), undeclare."""
        self._closing = True
        pending = list(self._tasks)
        if pending:
            _, late = await asyncio.wait(pending, timeout=timeout_s)
            for task in late:
                task.cancel()
            if late:
                await asyncio.wait(late, timeout=1.0)
        for entity in reversed(self._declared):
            entity.undeclare()
        self._declared.clear()
        self._closed = True


def _finish_error(query: zenoh.Query, err: ServiceError) -> None:
    try:
        query.reply_err(error_payload(err), encoding=encoding(f"{ENC_JSON};{SCHEMA_ERROR}"))
    finally:
        query.drop()
