"""The belief before a sortie, as the daemon serves it (``sar/<incident>/belief`` GeoTIFF), with what was flown
and walked so far and the hidden person (which the planner never sees) marked."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402
from pyproj import Transformer  # noqa: E402
from rasterio.io import MemoryFile  # noqa: E402

from gcs.geo.geodetic import LocalFrame  # noqa: E402
from planner.plan import TimedTrack  # noqa: E402
from planner.scenario import Scenario  # noqa: E402


def draw_belief(
    tiff: bytes,
    path: Path,
    frame: LocalFrame,
    scenario: Scenario,
    flown: list[TimedTrack],
    walked: list[TimedTrack],
    person_lonlat: np.ndarray,
    title: str,
) -> float | None:
    """``tiff`` (band 1: probability per cell) in its own CRS, the scenario's sectors, the tracks (ENU in
    ``frame``) and the person (lon, lat) over it; returns the belief's ``pos_so_far`` (its GeoTIFF tag)."""
    with MemoryFile(tiff) as mem, mem.open() as src:
        cells = src.read(1)
        left, bottom, right, top = src.bounds
        to_tiff = Transformer.from_crs("EPSG:4326", src.crs.to_wkt(), always_xy=True)
        tags = src.tags()

    def xy(points_enu_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lonlat = frame.to_wgs84_deg(points_enu_m)
        return to_tiff.transform(lonlat[:, 0], lonlat[:, 1])

    fig, ax = plt.subplots(figsize=(7.0, 6.2), constrained_layout=True)
    im = ax.imshow(np.ma.masked_invalid(cells), extent=(left, right, bottom, top), cmap="hot_r",
                   interpolation="nearest")  # fmt: skip
    plt.colorbar(im, ax=ax, label="P(person in cell)", shrink=0.8)
    for sector in scenario.sectors:
        x, y = xy(sector.polygon_enu_m)
        ax.add_patch(Polygon(np.column_stack([x, y]), closed=True, fill=False, ec="k", ls="--", lw=0.8))
    for i, t in enumerate(walked):
        x, y = xy(t.positions_enu_m)
        ax.plot(x, y, color="tab:blue", lw=1.0, label="teams (GPS)" if i == 0 else None)
    for i, t in enumerate(flown):
        x, y = xy(t.positions_enu_m)
        ax.plot(x, y, color="tab:green", lw=1.2, label="UAVs flown" if i == 0 else None)
    lx, ly = xy(scenario.lkp_enu_m[None])
    ax.plot(lx, ly, marker="*", ms=14, color="magenta", mec="k", ls="none", label="LKP")
    px, py = to_tiff.transform([float(person_lonlat[0])], [float(person_lonlat[1])])
    inside = left <= px[0] <= right and bottom <= py[0] <= top
    ax.plot(px, py, marker="X", ms=10, color="cyan", mec="k", ls="none",
            label="the person (hidden)" + ("" if inside else ": off this map"))  # fmt: skip
    pos = tags.get("SAR_POS_SO_FAR")
    ax.set_title(f"belief {title}" + (f"; POS so far {100 * float(pos):.1f} %" if pos else ""), fontsize=9)
    ax.set_xlim(left, right)
    ax.set_ylim(bottom, top)
    ax.set_aspect("equal")
    ax.set_xlabel("east (m, incident frame)")
    ax.set_ylabel("north (m)")
    ax.legend(fontsize=7, loc="upper right")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return float(pos) if pos else None
