"""The incident's local metric frame and its conversions to and from WGS84, in one place.

The frame is a transverse Mercator projection tangent at the search area's south-west corner (scale 1
there, WGS84 datum): ``x`` east and ``y`` north in metres. Over a 10 km area its scale error stays below
1e-6, so distances and areas in it are true ground metres (unlike Web Mercator's 1/cos(lat) stretch).
Heights are not part of the projection; they travel separately with their kind in the name
(``alt_amsl_m``, ``alt_agl_m``, ``alt_rel_home_m``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pyproj import CRS, Transformer

from planner.scenario import GeoOrigin

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class LocalFrame:
    """Vectorised WGS84 <-> local ENU (metres) conversions around ``origin``."""

    origin: GeoOrigin
    crs: CRS = field(init=False, repr=False)
    _to_local: Transformer = field(init=False, repr=False)
    _to_wgs84: Transformer = field(init=False, repr=False)

    def __post_init__(self) -> None:
        crs = CRS.from_proj4(
            f"+proj=tmerc +lat_0={self.origin.lat_deg!r} +lon_0={self.origin.lon_deg!r} +k=1 "
            "+x_0=0 +y_0=0 +datum=WGS84 +units=m +no_defs"
        )
        object.__setattr__(self, "crs", crs)
        object.__setattr__(self, "_to_local", Transformer.from_crs("EPSG:4326", crs, always_xy=True))
        object.__setattr__(self, "_to_wgs84", Transformer.from_crs(crs, "EPSG:4326", always_xy=True))

    def to_enu_m(self, lon_deg: ArrayLike, lat_deg: ArrayLike) -> FloatArray:
        """``(n, 2)`` local ``[x, y]`` metres for WGS84 longitudes and latitudes (degrees)."""
        x, y = self._to_local.transform(np.asarray(lon_deg, dtype=np.float64), np.asarray(lat_deg, dtype=np.float64))
        return np.stack([np.atleast_1d(x), np.atleast_1d(y)], axis=-1)

    def to_wgs84_deg(self, points_enu_m: ArrayLike) -> FloatArray:
        """``(n, 2)`` ``[lon, lat]`` degrees for ``(n, 2)`` local points in metres."""
        p = np.atleast_2d(np.asarray(points_enu_m, dtype=np.float64))
        lon, lat = self._to_wgs84.transform(p[:, 0], p[:, 1])
        return np.stack([np.atleast_1d(lon), np.atleast_1d(lat)], axis=-1)
