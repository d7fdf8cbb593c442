"""The incident's local metric frame and its conversions to and from WGS84, in one place.

The frame is a transverse Mercator projection tangent at the search area's south-west corner (scale 1
there, WGS84 datum): ``x`` east and ``y`` north in metres. Over a 10 km area its scale error stays below
1e-6, so distances and areas in it are true ground metres (unlike Web Mercator's 1/cos(lat) stretch).
Heights are not part of the projection; they travel separately with their kind in the name
(``alt_amsl_m``, ``alt_agl_m``, ``alt_rel_home_m``). Also here: MAVLink ``degE7`` integers, altitude-kind
helpers, and vertical datums (:func:`vertical_shift`), which refuses a shift PROJ cannot really apply.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
import pyproj.datadir
from numpy.typing import ArrayLike, NDArray
from pyproj import CRS, Transformer
from pyproj.transformer import TransformerGroup

from gcs.errors import GcsError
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


# ---------------------------------------------------------------------------------------------------------
# MAVLink integer coordinates
# ---------------------------------------------------------------------------------------------------------

DEG_E7 = 1e7  # MISSION_ITEM_INT x/y: degrees * 1e7 as int32


def deg_to_e7(deg: ArrayLike) -> NDArray[np.int64]:
    """Degrees -> MAVLink ``degE7`` integers (rounded to nearest, about 1.1 cm in latitude)."""
    return np.asarray(np.rint(np.asarray(deg, dtype=np.float64) * DEG_E7), dtype=np.int64)


def e7_to_deg(e7: ArrayLike) -> FloatArray:
    """MAVLink ``degE7`` integers -> degrees."""
    return np.asarray(np.asarray(e7, dtype=np.float64) / DEG_E7, dtype=np.float64)


# ---------------------------------------------------------------------------------------------------------
# Vertical datums
# ---------------------------------------------------------------------------------------------------------
#
# Assumption (stated, and checked where it matters): DEM heights are orthometric, i.e. "mean sea level"
# heights, which is what MAVLink's AMSL frames (MAV_FRAME_GLOBAL*, not RELATIVE) expect. A DEM whose datum
# is named but unspecific ("MSL", "synthetic", "unknown") is taken as the vehicles' MSL as it is. A DEM on a
# named geoid that differs from the one the vehicles use, or an ellipsoidal DEM, needs a geoid grid;
# pyproj then silently returns heights unchanged when that grid is missing (terrain-and-sectors.md 5.1),
# so :func:`vertical_shift` detects that case and raises instead.

EGM96 = "EGM96"
EGM2008 = "EGM2008"
WGS84_ELLIPSOID = "WGS84_ELLIPSOID"
UNSPECIFIED_MSL = "MSL"
AS_DEM = "as_dem"

_DATUM_CRS = {EGM96: "EPSG:4326+5773", EGM2008: "EPSG:4326+3855", WGS84_ELLIPSOID: "EPSG:4979"}
_DATUM_ALIASES = {
    "egm96": EGM96, "epsg:5773": EGM96, "epsg:9707": EGM96, "egm96 height": EGM96,
    "egm2008": EGM2008, "egm08": EGM2008, "epsg:3855": EGM2008, "epsg:9518": EGM2008, "egm2008 height": EGM2008,
    "wgs84_ellipsoid": WGS84_ELLIPSOID, "wgs84": WGS84_ELLIPSOID, "wgs 84": WGS84_ELLIPSOID,
    "ellipsoidal": WGS84_ELLIPSOID, "epsg:4979": WGS84_ELLIPSOID,
    "msl": UNSPECIFIED_MSL, "amsl": UNSPECIFIED_MSL, "orthometric": UNSPECIFIED_MSL,
    "synthetic": UNSPECIFIED_MSL, "unknown": UNSPECIFIED_MSL,
}  # fmt: skip
VEHICLE_DATUMS = (AS_DEM, EGM96, EGM2008)


class VerticalDatumError(GcsError, ValueError):
    """A height datum is unknown, or a needed datum shift cannot be applied (e.g. missing geoid grid)."""


def canonical_datum(name: str) -> str:
    """Canonical datum name (``EGM96``, ``EGM2008``, ``WGS84_ELLIPSOID`` or ``MSL``) for a name or EPSG code."""
    key = str(name).strip().lower()
    if key not in _DATUM_ALIASES:
        known = sorted({*_DATUM_ALIASES})
        raise VerticalDatumError(f"unknown vertical datum {name!r} (known: {known})")
    return _DATUM_ALIASES[key]


@dataclass(frozen=True)
class VerticalShift:
    """Converts heights from ``source_datum`` to ``target_datum``; identity when ``transformer`` is None."""

    source_datum: str
    target_datum: str
    transformer: Transformer | None = field(default=None, repr=False)
    note: str = ""

    @property
    def is_identity(self) -> bool:
        return self.transformer is None

    def apply(self, lon_deg: ArrayLike, lat_deg: ArrayLike, height_m: ArrayLike) -> FloatArray:
        """Heights in the target datum, ``(n,)``; raises when a point lies outside the geoid grid."""
        h = np.atleast_1d(np.asarray(height_m, dtype=np.float64))
        if self.transformer is None:
            return h.copy()
        lon = np.broadcast_to(np.asarray(lon_deg, dtype=np.float64), h.shape)
        lat = np.broadcast_to(np.asarray(lat_deg, dtype=np.float64), h.shape)
        _, _, out = self.transformer.transform(lon, lat, h)
        out = np.atleast_1d(np.asarray(out, dtype=np.float64))
        if not np.all(np.isfinite(out)):
            k = int(np.argmin(np.isfinite(out)))
            raise VerticalDatumError(
                f"{self.source_datum} -> {self.target_datum}: no geoid value at lat {float(lat[k]):.6f}, "
                f"lon {float(lon[k]):.6f} deg (outside the grid's coverage?)"
            )
        return out


def use_geoid_grid_dir(path: str) -> None:
    """Let PROJ find geoid grids in ``path`` too (e.g. ``/usr/share/proj`` from Debian's ``proj-data``)."""
    if path:
        pyproj.datadir.append_data_dir(path)


def vertical_shift(dem_datum: str, vehicle_datum: str = AS_DEM) -> VerticalShift:
    """How DEM heights become the heights the vehicles call AMSL.

    ``vehicle_datum`` is ``"as_dem"`` (the vehicles' MSL is taken to be the DEM's orthometric datum), or a
    named geoid (``"EGM96"``, ``"EGM2008"``). Raises :class:`VerticalDatumError` when a shift is needed but
    PROJ cannot do it (geoid grid not installed), instead of returning unchanged heights.
    """
    source = canonical_datum(dem_datum)
    if vehicle_datum == AS_DEM:
        if source == WGS84_ELLIPSOID:
            raise VerticalDatumError(
                f"DEM heights are ellipsoidal ({dem_datum!r}) but MAVLink AMSL frames need orthometric "
                "heights: set mission.vehicle_vertical_datum to 'EGM96' or 'EGM2008' (and install that geoid grid)"
            )
        return VerticalShift(source, source, note="vehicles' MSL taken as the DEM's datum")
    target = canonical_datum(vehicle_datum)
    if target not in (EGM96, EGM2008):
        raise VerticalDatumError(f"vehicle vertical datum must be one of {list(VEHICLE_DATUMS)}, got {vehicle_datum!r}")
    if source == UNSPECIFIED_MSL:
        return VerticalShift(source, target, note=f"DEM datum {dem_datum!r} unspecified: heights taken as {target}")
    if source == target:
        return VerticalShift(source, target)
    return VerticalShift(source, target, _checked_transformer(source, target))


def _checked_transformer(source: str, target: str) -> Transformer:
    fix = (
        "install the geoid grid (Debian 'proj-data', or us_nga_egm96_15.tif / us_nga_egm08_25.tif from "
        "PROJ-data) and set mission.geoid_grid_dir or PROJ_DATA"
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "Best transformation is not available": checked below
        group = TransformerGroup(_DATUM_CRS[source], _DATUM_CRS[target], always_xy=True)
    if not group.transformers or not group.best_available:
        raise VerticalDatumError(f"cannot shift heights {source} -> {target}: the geoid grid is missing; {fix}")
    transformer = group.transformers[0]
    definition = transformer.definition.lower()
    if "noop" in definition or "ballpark" in transformer.description.lower() or "grids=" not in definition:
        raise VerticalDatumError(
            f"cannot shift heights {source} -> {target}: PROJ offers only a no-op ({transformer.description!r}); {fix}"
        )
    return transformer
