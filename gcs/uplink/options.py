"""Timeouts and retries of the fleet uplink (the ``[uplink]`` config table)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from gcs.errors import ConfigError


@dataclass(frozen=True, slots=True)
class UploadOptions:
    """How hard the uplink tries, and how long it waits.

    discovery_timeout_s: how long ``Fleet`` waits for every configured vehicle's first heartbeat.
    upload_attempts: whole-transfer tries per plan type (MAVSDK gives up on an item after 5 sends,
        about 2.5 s without progress; every retry restarts the stop-and-wait transfer from item 0).
    verify_attempts: download tries when verifying one plan type.
    retry_delay_s: pause before the n-th retry is n * retry_delay_s (lets a busy vehicle time out).
    transfer_timeout_s / transfer_timeout_per_item_s: bound on one MAVSDK transfer call, as
        base + per_item * items (MAVSDK's own timeouts normally end it much earlier).
    vehicle_timeout_s: bound on everything done for one vehicle in one call.
    reconnect_timeout_s: after a failure on a vehicle whose heartbeat stopped, how long to wait for it.
    verify: download and compare every plan after uploading it.
    replace_empty: an empty fence or rally list clears what the vehicle holds (so that it holds
        exactly the plan); when false, empty lists leave the vehicle's fence/rally untouched.
    """

    discovery_timeout_s: float = 10.0
    upload_attempts: int = 4
    verify_attempts: int = 3
    retry_delay_s: float = 1.0
    transfer_timeout_s: float = 15.0
    transfer_timeout_per_item_s: float = 1.0
    vehicle_timeout_s: float = 900.0
    reconnect_timeout_s: float = 5.0
    verify: bool = True
    replace_empty: bool = True

    def __post_init__(self) -> None:
        for name in ("upload_attempts", "verify_attempts"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ConfigError(f"uplink.{name}", f"must be an integer >= 1, got {value!r}")
        for name in (
            "discovery_timeout_s",
            "retry_delay_s",
            "transfer_timeout_s",
            "transfer_timeout_per_item_s",
            "vehicle_timeout_s",
            "reconnect_timeout_s",
        ):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise ConfigError(f"uplink.{name}", f"must be a finite number >= 0 s, got {value!r}")

    def transfer_budget_s(self, n_items: int) -> float:
        return self.transfer_timeout_s + self.transfer_timeout_per_item_s * n_items
