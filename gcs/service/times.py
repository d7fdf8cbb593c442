"""Absolute times on the wire: ISO 8601 strings with a zone <-> integer microseconds since 1970-01-01 UTC."""

from __future__ import annotations

import time
from datetime import UTC, datetime, timedelta
from typing import Any

from gcs.service.protocol import Code, ServiceError

_EPOCH = datetime(1970, 1, 1, tzinfo=UTC)
_US = timedelta(microseconds=1)


def format_utc(time_us: int) -> str:
    """``2026-05-01T10:00:00Z`` (``.123456`` when there are fractions of a second)."""
    stamp = _EPOCH + time_us * _US
    return stamp.isoformat(timespec="microseconds" if stamp.microsecond else "seconds").replace("+00:00", "Z")


def parse_time(value: Any, field: str, code: str = Code.INVALID_VALUE) -> int:
    """An ISO 8601 time with a zone (or ``Z``) -> microseconds since the epoch; ``code`` (naming ``field``)
    otherwise."""
    if not isinstance(value, str):
        raise ServiceError(code, f"must be an ISO 8601 time string, got {value!r}", field)
    try:
        stamp = datetime.fromisoformat(value.strip())
    except ValueError:
        raise ServiceError(code, f"not an ISO 8601 time, got {value!r}", field) from None
    if stamp.tzinfo is None:
        raise ServiceError(code, f"needs a zone (e.g. 'Z' or '+02:00'), got {value!r}", field)
    return (stamp - _EPOCH) // _US


def now_us() -> int:
    return (datetime.now(UTC) - _EPOCH) // _US


class Clock:
    """The daemon's clock: the wall clock, or (``rate`` > 1, simulations) one running ``rate`` times faster from
    the moment it was made, so that vehicles flown at ``time_scale = rate`` keep their real speeds on it. A
    simulation may hold it (:meth:`hold`, :meth:`release`) while it computes, so that its planning time does not
    count ``rate`` times over."""

    def __init__(self, rate: float = 1.0) -> None:
        self.rate = rate
        self._wall0_us = now_us()
        self._mono0_s = time.monotonic()
        self._held_us: int | None = None

    def now_us(self) -> int:
        if self._held_us is not None:
            return self._held_us
        if self.rate == 1.0:
            return now_us()
        return self._wall0_us + int((time.monotonic() - self._mono0_s) * self.rate * 1e6)

    def hold(self) -> None:
        """Stop the clock where it is (simulations only)."""
        if self.rate == 1.0:
            raise ValueError("the wall clock cannot be held: only a simulation's clock (clock_rate != 1)")
        if self._held_us is None:
            self._held_us = self.now_us()

    def release(self) -> None:
        """Run on from where it was held."""
        if self._held_us is None:
            return
        held, self._held_us = self._held_us, None
        self._wall0_us, self._mono0_s = held, time.monotonic()
