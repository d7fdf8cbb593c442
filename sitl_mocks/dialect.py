"""The MAVLink 2 dialect the mocks speak, and the enum values they use by name.

``MAVLINK20=1`` is set (if unset) before pymavlink is imported, as pymavlink's own tests do, so that
``mavutil`` users in the same process also frame MAVLink 2. The ``v20.common`` dialect is MAVLink 2 by
construction. pymavlink 2.4.50 ships a ``common.xml`` that predates the ``opaque_id`` / ``mission_id``
extension fields, so the mocks cannot send them: receivers read them as 0 ("not supported"), which the
mission protocol allows.
"""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")

from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

MAVLink = mavlink.MAVLink
MAVLinkMessage = mavlink.MAVLink_message

GCS_COMPONENT_IDS = (0, mavlink.MAV_COMP_ID_AUTOPILOT1, mavlink.MAV_COMP_ID_MISSIONPLANNER)

MISSION_TYPES = (
    mavlink.MAV_MISSION_TYPE_MISSION,
    mavlink.MAV_MISSION_TYPE_FENCE,
    mavlink.MAV_MISSION_TYPE_RALLY,
)

__all__ = ["GCS_COMPONENT_IDS", "MISSION_TYPES", "MAVLink", "MAVLinkMessage", "mavlink"]
