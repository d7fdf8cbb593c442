"""Pictures for people: terrain, searcher paths, lost-person heatmaps (matplotlib, no display needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

from planner.lost_person import Heatmap  # noqa: E402
from planner.scenario import Scenario  # noqa: E402
from planner.searcher import SearcherTrack  # noqa: E402

SEARCHER_COLOUR = "tab:blue"


def draw_terrain(ax: Axes, scenario: Scenario, filled: bool) -> None:
    """Elevation as filled colour (``filled``) or as labelled contour lines."""
    g = scenario.grid
    x, y = g.x_centres_m(), g.y_centres_m()
    z = scenario.terrain.elevation_amsl_m
    if filled:
        im = ax.contourf(x, y, z, levels=20, cmap="terrain")
        plt.colorbar(im, ax=ax, label="elevation (m AMSL)", shrink=0.8)
    cs = ax.contour(x, y, z, levels=12, colors="k", linewidths=0.5, alpha=0.6)
    ax.clabel(cs, fontsize=6, fmt="%.0f")
    _frame(ax, scenario)


def draw_scenario_features(ax: Axes, scenario: Scenario) -> None:
    """Sector outlines, no-fly zones (yellow, as in the paper) and the LKP."""
    for sector in scenario.sectors:
        ax.add_patch(Polygon(sector.polygon_enu_m, closed=True, fill=False, ec="k", ls="--", lw=0.8))
        cx, cy = sector.polygon_enu_m.mean(axis=0)
        ax.text(cx, cy, sector.sector_id, fontsize=9, ha="center", alpha=0.6)
    for zone in scenario.no_fly_zones:
        ax.add_patch(Circle(tuple(zone.centre_enu_m), zone.radius_m, fc="yellow", ec="goldenrod", alpha=0.6))
    ax.plot(*scenario.lkp_enu_m, marker="*", ms=14, color="magenta", mec="k", ls="none", label="LKP")


def draw_searchers(ax: Axes, tracks: tuple[SearcherTrack, ...] | list[SearcherTrack], waypoints: bool) -> None:
    """Searcher tracks in blue, with their waypoints as coloured dots (one colour per searcher)."""
    colours = plt.get_cmap("tab10")
    for i, track in enumerate(tracks):
        label = "searcher paths" if i == 0 else None
        ax.plot(track.positions_enu_m[:, 0], track.positions_enu_m[:, 1], color=SEARCHER_COLOUR, lw=1.2, label=label)
        if waypoints:
            wp = track.waypoints_enu_m
            ax.scatter(wp[:, 0], wp[:, 1], s=16, color=colours(i % 10), zorder=5, edgecolors="k", linewidths=0.3)


def draw_heatmap(ax: Axes, heatmap: Heatmap, label: str = "P(lost person in cell)") -> None:
    g = heatmap.grid
    x_min, x_max, y_min, y_max = g.extent_m
    im = ax.imshow(
        heatmap.probability, origin="lower", extent=(x_min, x_max, y_min, y_max), cmap="hot_r", interpolation="nearest"
    )
    plt.colorbar(im, ax=ax, label=label, shrink=0.8)


def plot_terrain_and_searchers(scenario: Scenario, tracks: tuple[SearcherTrack, ...], path: Path) -> None:
    """The paper's Fig. 2: (a) the terrain, (b) anticipated searcher paths and their waypoints."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(13, 5.5), constrained_layout=True)
    draw_terrain(a, scenario, filled=True)
    a.set_title("(a) terrain")
    draw_terrain(b, scenario, filled=False)
    draw_scenario_features(b, scenario)
    draw_searchers(b, tracks, waypoints=True)
    b.set_title("(b) anticipated searcher paths (blue), waypoints (dots)")
    b.legend(loc="upper right", fontsize=7)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def plot_heatmaps(
    scenario: Scenario, heatmaps: dict[str, Heatmap], tracks: tuple[SearcherTrack, ...], path: Path
) -> None:
    """The paper's Fig. 4a for each lost-person model: heatmap, contours, searcher paths, waypoints."""
    fig, axes = plt.subplots(1, len(heatmaps), figsize=(6.5 * len(heatmaps), 5.5), constrained_layout=True)
    for ax, (name, hm) in zip(np.atleast_1d(axes), heatmaps.items(), strict=True):
        draw_heatmap(ax, hm)
        draw_terrain(ax, scenario, filled=False)
        draw_scenario_features(ax, scenario)
        draw_searchers(ax, tracks, waypoints=True)
        ax.set_title(f"{name} model: {hm.n_walkers} walkers, {hm.outside_mass:.1%} outside the area")
        ax.legend(loc="upper right", fontsize=7)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def _frame(ax: Axes, scenario: Scenario) -> None:
    x_min, x_max, y_min, y_max = scenario.grid.extent_m
    ax.set_xlim(x_min, x_max)
    ax.set_ylim(y_min, y_max)
    ax.set_aspect("equal")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
