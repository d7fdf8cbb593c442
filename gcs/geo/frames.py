"""Local frames are costly to build (pyproj transformers, ~10 ms each) and cheap to share: a small cache.

pyproj (>= 3.1) makes transformers thread-safe, so a cached :class:`~gcs.geo.geodetic.LocalFrame` may be used from
the event loop and from worker threads alike.
"""

from __future__ import annotations

import threading
from collections import OrderedDict

from gcs.geo.geodetic import LocalFrame
from planner.scenario import GeoOrigin

_LOCK = threading.Lock()
_FRAMES: OrderedDict[GeoOrigin, LocalFrame] = OrderedDict()
_MAX_FRAMES = 64


def frame_at(origin: GeoOrigin) -> LocalFrame:
    """The local frame tangent at ``origin`` (cached, least recently used dropped first)."""
    with _LOCK:
        frame = _FRAMES.get(origin)
        if frame is not None:
            _FRAMES.move_to_end(origin)
            return frame
    frame = LocalFrame(origin)
    with _LOCK:
        _FRAMES[origin] = frame
        while len(_FRAMES) > _MAX_FRAMES:
            _FRAMES.popitem(last=False)
    return frame


def frame_near(lon_deg: float, lat_deg: float, step_deg: float = 0.01) -> LocalFrame:
    """A metric frame within ``step_deg`` of a point: for geometry checks that need metres, not a given origin."""
    lat = min(max(round(lat_deg / step_deg) * step_deg, -89.0), 89.0)
    lon = min(max(round(lon_deg / step_deg) * step_deg, -180.0), 180.0)
    return frame_at(GeoOrigin(round(lat, 6), round(lon, 6)))
