"""A real DEM that ships with a package: a window of matplotlib's SRTM sample, written as a GeoTIFF.

matplotlib (a dependency) ships ``mpl-data/sample_data/jacksboro_fault_dem.npz``: 344 x 403 int16 heights in
metres on a 3 arc-second grid (``dx = dy = 1/1200`` deg) over the Jacksboro fault and the Cumberland Mountains,
Campbell County, Tennessee. Its ``README.txt`` says nothing about it; the pull request that added it
(matplotlib/matplotlib#3291, J. Kington, 2014) calls it "SRTM elevation data (public domain)". SRTM (NASA/NGA
Shuttle Radar Topography Mission, distributed by USGS EROS) is a U.S. Government product without use
restrictions; its heights refer to the EGM96 geoid and its positions to WGS84, so the GeoTIFF is EPSG:4326
with EGM96 heights (the compound EPSG:4326+5773, and a ``vertical_datum`` tag as ``terrain.tif`` has).

Row order and extent, checked rather than assumed: ``ymin`` (36.733) is the *northern* edge and row 0 the
northernmost row (the npz's names follow ``imshow``'s default ``origin='upper'``): a hillshade of it shows the
Jacksboro fault running south-south-east from the south-western end of Pine Mountain towards Jacksboro,
which lies south of the sample. ``xmin``/``xmax``/``ymin``/``ymax`` are the outer pixel edges: their span is
exactly 403 and 344 pixels, and they lie half a pixel off whole multiples of 3 arc-seconds, where SRTM puts
its pixel centres. Nothing is resampled here: the window's values are the sample's, exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rasterio
from affine import Affine
from numpy.typing import NDArray

from gcs.errors import DemError

SAMPLE_FILE = "jacksboro_fault_dem.npz"
SAMPLE_CRS = "EPSG:4326+5773"  # WGS 84 + EGM96 height
VERTICAL_DATUM = "EGM96"
NODATA = -32768  # SRTM's void value
SOURCE = (
    "SRTM 3 arc-second elevation (NASA/NGA, distributed by USGS EROS), as shipped by matplotlib in "
    "mpl-data/sample_data/jacksboro_fault_dem.npz (matplotlib/matplotlib#3291)"
)
LICENCE = "public domain (U.S. Government work; SRTM data carry no use restrictions)"
_PIXELS_PER_DEG = 1200.0


@dataclass(frozen=True, slots=True)
class PixelWindow:
    """Rows and columns of the sample: ``row_north`` is the northernmost row (row 0 is the north edge)."""

    row_north: int
    col_west: int
    rows: int
    cols: int


# The crop of config/scenarios/real.toml: 56 x 69 pixels, about 5.18 km x 5.14 km (docs/scenarios.md).
REAL_SCENARIO_WINDOW = PixelWindow(row_north=224, col_west=124, rows=56, cols=69)


@dataclass(frozen=True, slots=True)
class SampleDem:
    """The whole sample: heights (row 0 north) and its outer edges in degrees."""

    elevation_m: NDArray[np.int16]
    west_deg: float
    north_deg: float
    pixel_deg: float


def sample_path() -> Path:
    """Where the installed matplotlib keeps the sample."""
    from matplotlib import cbook

    return Path(cbook.get_sample_data(SAMPLE_FILE, asfileobj=False))


def load_sample(path: Path | str | None = None) -> SampleDem:
    """Read the sample (default: matplotlib's copy) and check that its extent is what the docstring says."""
    with np.load(path if path is not None else sample_path()) as npz:
        z = np.asarray(npz["elevation"])
        dx, dy = float(npz["dx"]), float(npz["dy"])
        west, east, north, south = (float(npz[k]) for k in ("xmin", "xmax", "ymin", "ymax"))
    rows, cols = z.shape
    step = 1.0 / _PIXELS_PER_DEG
    checks = {
        "3 arc-second pixels": abs(dx - step) < 1e-9 and abs(dy - step) < 1e-9,
        "ymin is the north edge": north > south,
        "the extent spans whole pixels": abs(east - west - cols * dx) < 1e-6 and abs(north - south - rows * dy) < 1e-6,
        "int16 heights": z.dtype == np.int16,
    }
    failed = [name for name, ok in checks.items() if not ok]
    if failed:
        raise DemError(f"{SAMPLE_FILE} is not the sample this converter expects: {', '.join(failed)} fails")
    return SampleDem(z, west, north, step)


def window_transform(sample: SampleDem, window: PixelWindow) -> Affine:
    """North-up pixel -> lon/lat transform of ``window`` (its top-left corner is the window's NW pixel edge)."""
    p = sample.pixel_deg
    west = sample.west_deg + window.col_west * p
    north = sample.north_deg - window.row_north * p
    return Affine(p, 0.0, west, 0.0, -p, north)


def crop(sample: SampleDem, window: PixelWindow) -> NDArray[np.int16]:
    """The window's heights, exactly as in the sample (row 0 north)."""
    n_rows, n_cols = sample.elevation_m.shape
    w = window
    if w.row_north < 0 or w.col_west < 0 or w.rows < 2 or w.cols < 2 or w.row_north + w.rows > n_rows:
        raise DemError(f"window {w} does not fit the {n_rows} x {n_cols} sample")
    if w.col_west + w.cols > n_cols:
        raise DemError(f"window {w} does not fit the {n_rows} x {n_cols} sample")
    return sample.elevation_m[w.row_north : w.row_north + w.rows, w.col_west : w.col_west + w.cols].copy()


def write_sample_geotiff(
    out_path: Path | str, window: PixelWindow = REAL_SCENARIO_WINDOW, sample: SampleDem | None = None
) -> Path:
    """Write ``window`` of the sample as an int16 GeoTIFF (EPSG:4326 + EGM96 heights, north-up); returns its path."""
    sample = sample if sample is not None else load_sample()
    heights = crop(sample, window)
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    tags = {
        "vertical_datum": VERTICAL_DATUM,
        "units": "m AMSL",
        "source": SOURCE,
        "licence": LICENCE,
        "window": f"rows {window.row_north}..{window.row_north + window.rows - 1}, "
        f"cols {window.col_west}..{window.col_west + window.cols - 1} of {SAMPLE_FILE} (row 0 = north)",
    }
    profile = {"driver": "GTiff", "width": window.cols, "height": window.rows, "count": 1, "dtype": "int16"}
    with rasterio.open(
        out, "w", **profile, crs=SAMPLE_CRS, transform=window_transform(sample, window), nodata=NODATA,
        compress="deflate",
    ) as ds:  # fmt: skip
        ds.write(heights, 1)
        ds.set_band_description(1, f"elevation m ({VERTICAL_DATUM})")
        ds.update_tags(**tags)
    return out
