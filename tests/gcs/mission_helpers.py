"""Shared builders for the mission conversion tests: seeded terrains, curvy paths, plan directories."""

from __future__ import annotations

import dataclasses
import functools
import json
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gcs.config.load import load_config
from gcs.config.mission import MissionParams
from gcs.geo.dem import write_terrain_geotiff
from gcs.geo.geodetic import LocalFrame, vertical_shift
from gcs.mission.site import MissionSite
from gcs.outputs.plan_geojson import plan_geojson
from planner import bezier
from planner.grid import GridSpec
from planner.plan import UavPath
from planner.scenario import GeoOrigin, NoFlyZone, Scenario, Sector
from planner.synthetic_terrain import SyntheticTerrainParams, generate_terrain
from planner.terrain import Terrain

FloatArray = NDArray[np.float64]
ORIGIN = GeoOrigin(47.3769, 8.5417)  # Zurich


@functools.cache
def _default_mission() -> MissionParams:
    return load_config().mission


def mission_params(**overrides: Any) -> MissionParams:
    """``[mission]`` as ``config/default.toml`` has it, with ``overrides`` (validated like a config file)."""
    return dataclasses.replace(_default_mission(), **overrides)


def terrain(seed: int = 0, size_m: float = 1200.0, resolution_m: float = 10.0, relief_m: float = 80.0) -> Terrain:
    grid = GridSpec.from_extent(size_m, size_m, resolution_m)
    return generate_terrain(grid, SyntheticTerrainParams(relief_m=relief_m), np.random.default_rng(seed))


def curvy_points(
    rng: np.random.Generator, size_m: float, n: int = 40, step_m: float = 40.0, margin_m: float = 150.0
) -> FloatArray:
    """``(n + 1, 2)`` heading random walk that turns back before leaving ``[margin, size - margin]``."""
    pts = [np.array([size_m / 2, size_m / 2])]
    heading = rng.uniform(0, 2 * np.pi)
    for _ in range(n):
        heading += rng.normal(0.0, 0.6)
        nxt = pts[-1] + step_m * np.array([np.cos(heading), np.sin(heading)])
        tries = 0
        while not np.all((nxt > margin_m) & (nxt < size_m - margin_m)) and tries < 16:
            heading += 0.4
            nxt = pts[-1] + step_m * np.array([np.cos(heading), np.sin(heading)])
            tries += 1
        pts.append(nxt)
    return np.asarray(pts)


def curvy_path(
    rng: np.random.Generator, size_m: float, uav_id: str = "uav1", n: int = 40, closed: bool = False
) -> UavPath:
    """A C1 Bezier chain through a random walk at 25-45 m AGL; ``closed``: then straight back to its start
    (a sortie recovered at its launch point)."""
    xy = curvy_points(rng, size_m, n)
    if closed:
        back = float(np.linalg.norm(xy[-1] - xy[0]))
        t = np.linspace(0.0, 1.0, max(2, int(np.ceil(back / 40.0)) + 1))[1:, None]
        xy = np.vstack([xy, xy[-1] + t * (xy[0] - xy[-1])])
    agl = 35.0 + 10.0 * np.sin(np.arange(len(xy)) / 5.0 + rng.uniform(0, 6))
    return UavPath(uav_id, bezier.polyline_to_chain(np.column_stack([xy, agl])), 8.0)


def site(t: Terrain, zones: tuple[NoFlyZone, ...] = (), datum: str = "synthetic") -> MissionSite:
    return MissionSite(LocalFrame(ORIGIN), t, vertical_shift(datum), zones)


def scenario(t: Terrain, zones: tuple[NoFlyZone, ...] = ()) -> Scenario:
    size = t.grid.size_x_m
    sector = Sector("A", np.array([[50.0, 50.0], [size / 2, 50.0], [size / 2, size / 2], [50.0, size / 2]]),
                    np.array([60.0, 60.0]), np.array([size / 2 - 10, size / 2 - 10]), 2, 1.2)  # fmt: skip
    return Scenario("test", ORIGIN, t, np.array([size / 2, size / 2]), (sector,), zones)


def write_plan_dir(directory: Path, scen: Scenario, paths: list[UavPath], tif: bool = True) -> Path:
    """``plan.geojson`` (+ ``terrain.tif``) as the planner writes them; returns the plan path."""
    directory.mkdir(parents=True, exist_ok=True)
    doc = plan_geojson(scen, paths, [], {})
    plan = directory / "plan.geojson"
    plan.write_text(json.dumps(doc))
    if tif:
        write_terrain_geotiff(directory / "terrain.tif", scen.terrain, LocalFrame(scen.origin))
    return plan
