"""The ``[uplink]`` section: timeouts and retries of the fleet uplink (``gcs.uplink``)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from gcs.config.reader import TableReader
from gcs.errors import ConfigError

TRANSFERS = ("direct", "mavsdk")
_FLOAT_OPTIONS = (
    "discovery_timeout_s",
    "retry_delay_s",
    "transfer_timeout_s",
    "transfer_timeout_per_item_s",
    "vehicle_timeout_s",
    "reconnect_timeout_s",
    "item_timeout_min_s",
    "item_timeout_max_s",
    "link_silence_timeout_s",
    "heartbeat_timeout_s",
)


@dataclass(frozen=True, slots=True)
class UploadOptions:
    """How hard the uplink tries, and how long it waits.

    discovery_timeout_s: how long ``Fleet`` waits for a vehicle's first heartbeat, counted from when its
        connection opened (a long-lived fleet does not wait again for a vehicle it has not heard by then).
    transfer: who carries uploads and downloads: ``"direct"`` (our mission-protocol client over
        MAVSDK's MavlinkDirect plugin, ``gcs.uplink.protocol``) or ``"mavsdk"`` (MAVSDK's mission_raw).
    upload_attempts: whole-transfer tries per plan type (every retry restarts the stop-and-wait
        transfer from item 0; MAVSDK's own client gives up on an item after 5 sends, about 2.5 s).
    verify_attempts: download tries when verifying one plan type.
    retry_delay_s: pause before the n-th retry is n * retry_delay_s (lets a busy vehicle time out).
    transfer_timeout_s / transfer_timeout_per_item_s: bound on one MAVSDK transfer call, as
        base + per_item * items (MAVSDK's own timeouts normally end it much earlier).
    vehicle_timeout_s: bound on everything done for one vehicle in one call.
    reconnect_timeout_s: after a failure on a vehicle whose heartbeat stopped, how long to wait for it.
    verify: download and compare every plan after uploading it.
    replace_empty: an empty fence or rally list clears what the vehicle holds (so that it holds
        exactly the plan); when false, empty lists leave the vehicle's fence/rally untouched.
    item_timeout_min_s / item_timeout_max_s: bounds of the direct client's re-send timeout, which
        otherwise follows the measured round trip (``gcs.uplink.retry``); stretched by half after each
        timeout in a row, up to the maximum.
    link_silence_timeout_s: a direct transfer with no progress for this long ends with TIMEOUT (it
        rides out fades shorter than that; PX4 itself drops a transfer after 5 s, ArduPilot after 8 s).
    download_window: item requests the direct client keeps in flight when downloading from ArduPilot
        (PX4 serves one at a time).
    heartbeat_timeout_s: a vehicle whose last HEARTBEAT is older than this counts as lost (its link
        state; MAVSDK's own heartbeat timeout is 3 s).
    """

    discovery_timeout_s: float
    upload_attempts: int
    verify_attempts: int
    retry_delay_s: float
    transfer_timeout_s: float
    transfer_timeout_per_item_s: float
    vehicle_timeout_s: float
    reconnect_timeout_s: float
    verify: bool
    replace_empty: bool
    transfer: str
    item_timeout_min_s: float
    item_timeout_max_s: float
    link_silence_timeout_s: float
    download_window: int
    heartbeat_timeout_s: float

    def __post_init__(self) -> None:
        if self.transfer not in TRANSFERS:
            raise ConfigError("uplink.transfer", f"must be one of {list(TRANSFERS)}, got {self.transfer!r}")
        for name in ("upload_attempts", "verify_attempts", "download_window"):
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
        self._check_protocol_times()

    def _check_protocol_times(self) -> None:
        for name in ("item_timeout_min_s", "item_timeout_max_s", "link_silence_timeout_s", "heartbeat_timeout_s"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ConfigError(f"uplink.{name}", f"must be a finite number > 0 s, got {value!r}")
        if self.item_timeout_max_s < self.item_timeout_min_s:
            raise ConfigError(
                "uplink.item_timeout_max_s",
                f"must be >= item_timeout_min_s ({self.item_timeout_min_s} s), got {self.item_timeout_max_s} s",
            )

    def transfer_budget_s(self, n_items: int) -> float:
        return self.transfer_timeout_s + self.transfer_timeout_per_item_s * n_items


def parse_uplink(t: TableReader) -> UploadOptions:
    values: dict[str, Any] = {name: t.number(name, "s", lambda x: x >= 0, ">= 0") for name in _FLOAT_OPTIONS}
    return UploadOptions(
        transfer=t.text("transfer", TRANSFERS),
        download_window=t.integer("download_window", 1),
        upload_attempts=t.integer("upload_attempts", 1),
        verify_attempts=t.integer("verify_attempts", 1),
        verify=t.flag("verify"),
        replace_empty=t.flag("replace_empty"),
        **values,
    )
