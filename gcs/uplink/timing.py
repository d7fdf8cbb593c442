"""Where the time of one fleet upload went: connecting, discovering, and each vehicle's transfers."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field


@dataclass(frozen=True, slots=True)
class VehicleTiming:
    """One vehicle: upload_s (its uploads, retries and any download proving an unconfirmed one),
    verify_s (downloads comparing what it holds, and making empty plans empty), total_s (all of it)."""

    upload_s: float
    verify_s: float
    total_s: float


@dataclass(frozen=True, slots=True)
class UploadTiming:
    """One ``Fleet.upload`` call.

    connect_s: opening connection URLs not open yet. discovery_s: waiting for vehicles not discovered yet
    (0 when all were already known). total_s: the whole call. vehicles: per vehicle that was reached
    (the vehicles run at once, so ``upload_s`` and ``verify_s`` are the slowest vehicle's).
    """

    connect_s: float
    discovery_s: float
    total_s: float
    vehicles: Mapping[str, VehicleTiming] = field(default_factory=dict)

    @property
    def upload_s(self) -> float:
        """The slowest vehicle's upload stage."""
        return max((v.upload_s for v in self.vehicles.values()), default=0.0)

    @property
    def verify_s(self) -> float:
        """The slowest vehicle's verification stage."""
        return max((v.verify_s for v in self.vehicles.values()), default=0.0)

    def describe(self) -> str:
        """One log line: the stages, then each vehicle."""
        stages = (
            f"connect {self.connect_s:.3f} s, discovery {self.discovery_s:.3f} s, upload {self.upload_s:.3f} s, "
            f"verify {self.verify_s:.3f} s, fleet total {self.total_s:.3f} s"
        )
        each = "; ".join(
            f"{uav_id} upload {v.upload_s:.3f} s verify {v.verify_s:.3f} s total {v.total_s:.3f} s"
            for uav_id, v in sorted(self.vehicles.items())
        )
        return f"{stages} ({each})" if each else stages
