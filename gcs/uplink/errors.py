"""Errors of the fleet uplink; each names the vehicle, the stage and the cause."""

from __future__ import annotations

from gcs.errors import GcsError


class UplinkError(GcsError):
    """A vehicle operation failed. ``reason`` is a MissionRawResult name or a short cause."""

    def __init__(self, uav_id: str, stage: str, reason: str, detail: str = "") -> None:
        self.uav_id, self.stage, self.reason, self.detail = uav_id, stage, reason, detail
        text = f"{uav_id}: {stage} failed: {reason}"
        super().__init__(f"{text} ({detail})" if detail else text)


class VehicleConnectError(UplinkError):
    """The vehicle was not discovered, reports another autopilot than configured, or disconnected."""


class MissionUploadError(UplinkError):
    """An upload or its verification failed (raised by ``VehicleResult.raise_for_failure``)."""


class MissionDownloadError(UplinkError):
    """A download failed."""
