"""Pictures for people: terrain, searcher paths, lost-person heatmaps (matplotlib, no display needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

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


UAV_COLOURS = ("tab:red", "darkred", "orangered", "firebrick", "salmon", "crimson", "maroon", "tomato")


def draw_uav_paths(ax: Axes, paths: list[NDArray[np.float64]], labels: list[str]) -> None:
    """UAV paths in red (shades per vehicle), start as a triangle, end as a square."""
    for i, (p, label) in enumerate(zip(paths, labels, strict=True)):
        colour = UAV_COLOURS[i % len(UAV_COLOURS)]
        ax.plot(p[:, 0], p[:, 1], color=colour, lw=1.8, label=label)
        ax.plot(p[0, 0], p[0, 1], marker="^", color=colour, mec="k", ms=8)
        ax.plot(p[-1, 0], p[-1, 1], marker="s", color=colour, mec="k", ms=7)


def plot_plan(
    scenario: Scenario,
    heatmap: Heatmap,
    tracks: tuple[SearcherTrack, ...],
    uav_paths: list[NDArray[np.float64]],
    uav_labels: list[str],
    title: str,
    path: Path,
) -> None:
    """The paper's Fig. 4a/5a: heatmap, searcher paths (blue), UAV paths (red), no-fly zones (yellow)."""
    fig, ax = plt.subplots(figsize=(8.5, 7.5), constrained_layout=True)
    draw_heatmap(ax, heatmap)
    draw_terrain(ax, scenario, filled=False)
    draw_scenario_features(ax, scenario)
    draw_searchers(ax, tracks, waypoints=False)
    draw_uav_paths(ax, uav_paths, uav_labels)
    ax.set_title(title, fontsize=10)
    ax.legend(loc="upper right", fontsize=7)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_plan_3d(
    scenario: Scenario, uav_paths_amsl: list[NDArray[np.float64]], uav_labels: list[str], path: Path
) -> None:
    """The paper's Fig. 4b/5b: the UAV paths in 3-D over the terrain surface, heights in m AMSL."""
    g = scenario.grid
    step = max(1, max(g.n_x, g.n_y) // 50)
    xx, yy = np.meshgrid(g.x_centres_m()[::step], g.y_centres_m()[::step])
    z = scenario.terrain.elevation_amsl_m[::step, ::step]
    fig = plt.figure(figsize=(9, 7), constrained_layout=True)
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(xx, yy, z, cmap="terrain", alpha=0.55, linewidth=0, antialiased=False)
    # the cylinders reach above the highest terrain too (a tower on a summit is not drawn underground)
    z_top = max([float(z.max()), *(float(p[:, 2].max()) for p in uav_paths_amsl)])
    for zone in scenario.no_fly_zones:
        theta = np.linspace(0, 2 * np.pi, 40)
        cx, cy = zone.centre_enu_m
        ring_x, ring_y = cx + zone.radius_m * np.cos(theta), cy + zone.radius_m * np.sin(theta)
        for zz in (float(z.min()), z_top):
            ax.plot(ring_x, ring_y, zz, color="goldenrod", lw=1.2)
        for k in range(0, 40, 5):  # the cylinder's walls
            ax.plot([ring_x[k]] * 2, [ring_y[k]] * 2, [float(z.min()), z_top], color="goldenrod", lw=0.8, alpha=0.8)
    for i, (p, label) in enumerate(zip(uav_paths_amsl, uav_labels, strict=True)):
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color=UAV_COLOURS[i % len(UAV_COLOURS)], lw=2, label=label)
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_zlabel("m AMSL")
    ax.set_title("UAV paths over the terrain (yellow: no-fly cylinders)")
    ax.legend(fontsize=7)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_pos_over_time(
    curves: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]],
    ylabel: str,
    path: Path,
    emphasis: tuple[str, ...] = (),
    title: str = "",
    level: float | None = None,
) -> None:
    """POS (or share found) against time for several plans; the curves named in ``emphasis`` drawn bold.
    ``level`` (a share, 0..1): a dashed line there, and a dot where each curve first reaches it."""
    fig, ax = plt.subplots(figsize=(7.5, 4.5), constrained_layout=True)
    for name, (t, y) in curves.items():
        bold = name in emphasis
        line = ax.plot(np.asarray(t) / 60.0, 100.0 * np.asarray(y), label=name, lw=2.8 if bold else 1.2,
                       alpha=1.0 if bold or not emphasis else 0.75, zorder=3 if bold else 2)[0]  # fmt: skip
        reached = np.asarray(y) >= (np.inf if level is None else level - 1e-12)
        if level is not None and reached.any():
            first = float(np.asarray(t)[np.argmax(reached)])
            ax.plot(first / 60.0, 100.0 * level, "o", color=line.get_color(), zorder=4)
    if level is not None:
        ax.axhline(100.0 * level, color="0.4", ls="--", lw=0.8, zorder=1)
        ax.annotate(f"{100 * level:.0f} % found", (0.01, 100.0 * level), xycoords=("axes fraction", "data"),
                    xytext=(0, 3), textcoords="offset points", fontsize=7, color="0.3")  # fmt: skip
    if title:
        ax.set_title(title, fontsize=9)
    ax.set_xlabel("time since the search started (min)")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=130)
    plt.close(fig)
