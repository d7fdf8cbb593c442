"""MAVSDK's C++ log lines, routed into the ``gcs.uplink.mavsdk`` logger instead of stdout.

MAVSDK warns about every give-up it makes ("retries exceeded"); the fleet reports those itself, per
vehicle, so its warnings are logged at INFO and only its errors at WARNING.
"""

from __future__ import annotations

import logging
import threading

from mavsdk import LogLevel, log_subscribe

logger = logging.getLogger("gcs.uplink.mavsdk")
_LEVELS = {
    LogLevel.DEBUG: logging.DEBUG,
    LogLevel.INFO: logging.DEBUG,
    LogLevel.WARN: logging.INFO,
    LogLevel.ERROR: logging.WARNING,
}
_lock = threading.Lock()
_installed = False


# Errors MAVSDK reports for a peer that has gone away (vehicles shut down first at the end of a session).
_BENIGN = ("Sending message failed",)


def _forward(level: LogLevel, message: str, file: str | None, line: int) -> bool:
    py_level = _LEVELS.get(level, logging.INFO)
    if py_level > logging.INFO and message.startswith(_BENIGN):
        py_level = logging.INFO
    logger.log(py_level, "%s (%s:%d)", message, file or "?", line)
    return True  # handled: MAVSDK does not print it


def route_mavsdk_logs() -> None:
    """Install the forwarder once per process (MAVSDK's log callback is process-wide)."""
    global _installed
    with _lock:
        if not _installed:
            log_subscribe(_forward)
            _installed = True
