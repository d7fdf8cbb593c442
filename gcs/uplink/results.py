"""The per-vehicle outcome of a fleet operation: ok, or the stage, item and cause that failed."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from gcs.uplink.errors import MissionUploadError, VehicleConnectError


class Stage(StrEnum):
    DISCOVER = "discover"
    UPLOAD_MISSION = "upload mission"
    UPLOAD_FENCE = "upload fence"
    UPLOAD_RALLY = "upload rally"
    VERIFY_MISSION = "verify mission"
    VERIFY_FENCE = "verify fence"
    VERIFY_RALLY = "verify rally"
    CLEAR = "clear"
    ARM = "arm"
    START = "start"
    DONE = "done"


KIND_NAMES = {0: "mission", 1: "fence", 2: "rally"}
UPLOAD_STAGES = {0: Stage.UPLOAD_MISSION, 1: Stage.UPLOAD_FENCE, 2: Stage.UPLOAD_RALLY}
VERIFY_STAGES = {0: Stage.VERIFY_MISSION, 1: Stage.VERIFY_FENCE, 2: Stage.VERIFY_RALLY}


@dataclass(frozen=True, slots=True)
class VehicleResult:
    """What happened on one vehicle.

    ok: everything asked for is done (and, for uploads with verification on, downloaded back equal).
    stage: where it ended (``done`` when ok).
    reason: the cause: a MissionRawResult name (``TIMEOUT``, ``TOO_MANY_MISSION_ITEMS``, ...) or
        ``NOT_DISCOVERED``, ``AUTOPILOT_MISMATCH``, ``DISCONNECTED``, ``VERIFY_MISMATCH``, ``EMPTY_MISSION``,
        ``INVALID_PLAN``, ``UNCONFIRMED``, ``GCS_TIMEOUT``, or at the ``arm`` stage of a start ``ARM_`` and a
        MAVSDK ActionResult name (``ARM_COMMAND_DENIED``, ...); empty when ok (see docs/uplink.md).
    detail: a sentence for the operator.
    item_seq: the item concerned, when known (first differing item on a verify mismatch; for an upload
        NACK or TIMEOUT, the item the vehicle was asking for, since MISSION_ACK does not name one; with
        ``transfer = "mavsdk"``, the last mission item MAVSDK sent).
    attempts: transfers tried in total. elapsed_s: wall time spent on this vehicle.
    verified: item counts downloaded back equal, per plan kind (``{"mission": 12, ...}``).
    """

    uav_id: str
    ok: bool
    stage: Stage
    reason: str = ""
    detail: str = ""
    item_seq: int | None = None
    attempts: int = 0
    elapsed_s: float = 0.0
    verified: Mapping[str, int] = field(default_factory=dict)

    def __str__(self) -> str:
        if self.ok:
            counts = ", ".join(f"{kind} {n}" for kind, n in self.verified.items())
            what = f" ({counts} items verified)" if counts else ""
            return f"{self.uav_id}: ok{what} in {self.elapsed_s:.1f} s, {self.attempts} transfer(s)"
        item = f" at item {self.item_seq}" if self.item_seq is not None else ""
        detail = f": {self.detail}" if self.detail else ""
        return (
            f"{self.uav_id}: FAILED in {self.stage}{item}: {self.reason}{detail} "
            f"({self.attempts} transfer(s), {self.elapsed_s:.1f} s)"
        )

    @property
    def connected(self) -> bool:
        """Whether the vehicle was reached at all (it got past discovery)."""
        return self.ok or self.stage != Stage.DISCOVER

    def raise_for_failure(self) -> None:
        """Raise ``VehicleConnectError`` / ``MissionUploadError`` unless ok."""
        if self.ok:
            return
        connection = self.stage == Stage.DISCOVER or self.reason == "DISCONNECTED"
        error = VehicleConnectError if connection else MissionUploadError
        raise error(self.uav_id, str(self.stage), self.reason, self.detail)


def format_results(results: Mapping[str, VehicleResult]) -> str:
    """One line per vehicle, failures last, then a summary line."""
    ordered = sorted(results.values(), key=lambda r: (not r.ok, r.uav_id))
    lines = [str(r) for r in ordered]
    n_ok = sum(r.ok for r in ordered)
    lines.append(f"{n_ok}/{len(ordered)} vehicles ok")
    return "\n".join(lines)


def result_json(result: VehicleResult) -> dict[str, Any]:
    """The JSON object of one vehicle's result (the daemon's ``upload`` reply and stored results): every
    field, plus ``message`` (the operator's line) and ``connected``."""
    return {
        "uav_id": result.uav_id,
        "ok": result.ok,
        "stage": str(result.stage),
        "reason": result.reason,
        "detail": result.detail,
        "item_seq": result.item_seq,
        "attempts": result.attempts,
        "elapsed_s": result.elapsed_s,
        "verified": dict(result.verified),
        "message": str(result),
        "connected": result.connected,
    }
