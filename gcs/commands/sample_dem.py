"""``sar-gcs sample-dem``: write a window of matplotlib's SRTM sample as a GeoTIFF (the real scenario's DEM)."""

from __future__ import annotations

import argparse
from pathlib import Path

from gcs.geo import sample_dem

DEFAULT = sample_dem.REAL_SCENARIO_WINDOW


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sample-dem", help="write a window of matplotlib's SRTM sample DEM as a GeoTIFF")
    p.add_argument(
        "--out", type=Path, required=True, help="GeoTIFF to write (config/scenarios/real_dem.tif: the committed one)"
    )
    p.add_argument(
        "--window",
        type=int,
        nargs=4,
        metavar=("ROW_NORTH", "COL_WEST", "ROWS", "COLS"),
        default=None,
        help="pixel window of the 344 x 403 sample, row 0 north (default: the real scenario's crop, "
        f"{DEFAULT.row_north} {DEFAULT.col_west} {DEFAULT.rows} {DEFAULT.cols})",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    window = DEFAULT if args.window is None else sample_dem.PixelWindow(*args.window)
    sample = sample_dem.load_sample()
    path = sample_dem.write_sample_geotiff(args.out, window, sample)
    t = sample_dem.window_transform(sample, window)
    heights = sample_dem.crop(sample, window)
    south_deg, east_deg = t.f + t.e * window.rows, t.c + t.a * window.cols
    print(
        f"wrote {path}: {window.cols} x {window.rows} pixels, lon {t.c:.6f}..{east_deg:.6f}, "
        f"lat {south_deg:.6f}..{t.f:.6f} deg, heights {heights.min()}..{heights.max()} m {sample_dem.VERTICAL_DATUM}\n"
        f"south-west corner (a scenario origin): origin_lat_deg = {south_deg!r}, origin_lon_deg = {t.c!r}"
    )
    return 0
