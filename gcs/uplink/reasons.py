"""What the uplink's result codes mean, and which of them a retry can cure."""

from __future__ import annotations

from gcs.uplink.client import GCS_TIMEOUT

PERMANENT = frozenset(
    {
        "TOO_MANY_MISSION_ITEMS",
        "UNSUPPORTED",
        "INVALID_ARGUMENT",
        "CURRENT_INVALID",
        "MISSION_TYPE_NOT_CONSISTENT",
        "NO_MISSION_AVAILABLE",
        "INT_MESSAGES_NOT_SUPPORTED",
    }
)
# the vehicle may hold the plan although no ACCEPTED was heard: only a download can tell
MAYBE_DONE = frozenset({"TIMEOUT", GCS_TIMEOUT, "UNCONFIRMED"})
ITEM_NACKS = frozenset(
    {"UNSUPPORTED", "INVALID_ARGUMENT", "PROTOCOL_ERROR", "DENIED", "INVALID_SEQUENCE", "TRANSFER_CANCELLED"}
)

REASONS = {
    "TIMEOUT": "no progress from the vehicle (direct transfers: for link_silence_timeout_s; MAVSDK: 5 sends, 2.5 s)",
    GCS_TIMEOUT: "the transfer exceeded its time bound",
    "UNCONFIRMED": "every item was sent but the vehicle never confirmed the upload (final MISSION_ACK lost?)",
    "TOO_MANY_MISSION_ITEMS": "the vehicle refused the item count (MAV_MISSION_NO_SPACE)",
    "UNSUPPORTED": "the vehicle refused an item: unsupported command or frame (MAV_MISSION_UNSUPPORTED[_FRAME])",
    "INVALID_ARGUMENT": "the vehicle refused an item parameter (MAV_MISSION_INVALID*, e.g. NaN)",
    "PROTOCOL_ERROR": "the vehicle answered MAV_MISSION_ERROR (busy, or an item it cannot store)",
    "DENIED": "the vehicle denied the transfer (MAV_MISSION_DENIED: another uploader?)",
    "TRANSFER_CANCELLED": "the vehicle cancelled the transfer (MAV_MISSION_OPERATION_CANCELLED)",
    "INVALID_SEQUENCE": "the vehicle saw an item out of order (MAV_MISSION_INVALID_SEQUENCE)",
    "BUSY": "MAVSDK is still busy with an earlier transfer to this vehicle",
    "INT_MESSAGES_NOT_SUPPORTED": "the vehicle does not advertise MAV_PROTOCOL_CAPABILITY_MISSION_INT",
    "DISCONNECTED": "the vehicle's heartbeat stopped",
}
