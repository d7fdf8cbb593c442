"""Errors raised by the I/O side (config, DEM, vehicles, service)."""

from __future__ import annotations


class GcsError(Exception):
    """Root of every error ``gcs`` raises on purpose."""


class ConfigError(GcsError, ValueError):
    """A configuration key is missing, unknown or has a bad value. ``key`` is the dotted TOML path."""

    def __init__(self, key: str, message: str) -> None:
        self.key = key
        super().__init__(f"{key}: {message}" if key else message)


class DemError(GcsError, ValueError):
    """A DEM file or tile cannot be read or does not cover what it must."""


class MissionError(GcsError, ValueError):
    """A path cannot become a safe mission, or a produced mission fails a final safety check.

    ``uav_id`` names the vehicle; ``seq`` the offending mission item when there is one.
    """

    def __init__(self, uav_id: str, message: str, seq: int | None = None) -> None:
        self.uav_id = uav_id
        self.seq = seq
        where = f"uav {uav_id!r}" + (f" item {seq}" if seq is not None else "")
        super().__init__(f"{where}: {message}")


class SortieError(MissionError):
    """A vehicle's sortie, timed along its produced mission items, does not fit: longer than its endurance less
    the reserve in the configured wind, no headway against the wind, or climbs/descents its airframe cannot fly."""
