"""``sar-gcs bench mission``: mission items per km of the waypoint selection vs fixed-spacing sampling.

Seeded curvy paths (a heading random walk with 40 m steps through a C1 Bezier chain, 30-50 m AGL) over
seeded synthetic terrain, converted at the configured tolerances. For each path: the greedy selection's
waypoints and mission items per km, the waypoints a naive sampler needs at the plan's 5 m vertex spacing,
and at the largest fixed spacing that still passes the same leg checks. JSON keys (a contract):
``cases`` (one entry per terrain relief with ``relief_m``, ``items_per_km``, ``waypoints_per_km``,
``fixed_5m_waypoints_per_km``, ``best_fixed_spacing_m``, ``best_fixed_waypoints_per_km``, medians over
``paths``), ``lateral_tolerance_m``, ``vertical_tolerance_m``, ``min_clearance_m``, ``seconds_per_path``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from gcs.config.load import load_config
from gcs.config.mission import MissionParams
from gcs.geo.geodetic import LocalFrame, vertical_shift
from gcs.mission.convert import convert_path
from gcs.mission.site import MissionSite, leg_limits
from gcs.mission.waypoints import first_violation, fixed_spacing_waypoints
from planner import bezier
from planner.grid import GridSpec
from planner.plan import UavPath
from planner.scenario import GeoOrigin
from planner.synthetic_terrain import SyntheticTerrainParams, generate_terrain

SPACINGS_M = (2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0, 16.0, 20.0, 25.0, 32.0, 40.0)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("mission", help="items per km of the waypoint selection vs fixed-spacing sampling")
    p.add_argument("--paths", type=int, default=8, help="seeded paths per terrain (default 8)")
    p.add_argument("--reliefs", default="0,40,120", help="terrain relief over 1.5 km, comma list in m")
    p.add_argument("--json", type=Path, default=None, help="also write the figures as JSON here")
    p.set_defaults(run=run)


def curvy_path(rng: np.random.Generator, size_m: float, steps: int = 60) -> UavPath:
    """A heading random walk (40 m steps, 0.6 rad/step) kept 150 m inside the area, 30-50 m AGL."""
    pts = [np.array([size_m / 2, size_m / 2])]
    heading = float(rng.uniform(0, 2 * np.pi))
    for _ in range(steps):
        heading += float(rng.normal(0.0, 0.6))
        for _ in range(16):
            nxt = pts[-1] + 40.0 * np.array([np.cos(heading), np.sin(heading)])
            if np.all((nxt > 150.0) & (nxt < size_m - 150.0)):
                break
            heading += 0.4
        pts.append(nxt)
    xy = np.asarray(pts)
    agl = 40.0 + 10.0 * np.sin(np.arange(len(xy)) / 5.0)
    return UavPath("bench", bezier.polyline_to_chain(np.column_stack([xy, agl])), 8.0)


def _one(site: MissionSite, params: MissionParams, seed: int) -> dict[str, float]:
    path = curvy_path(np.random.default_rng(seed), site.terrain.grid.size_x_m)
    t0 = time.perf_counter()
    cm = convert_path("bench", path.sample(1.0), site, params, "px4", 8.0)
    elapsed = time.perf_counter() - t0
    curve, km = cm.curve, cm.curve.total_length_m / 1000.0
    limits = leg_limits(params, site.keep_out_circles_m, False)
    passing = [
        s for s in SPACINGS_M if first_violation(curve, fixed_spacing_waypoints(curve, s), site.terrain, limits) is None
    ]
    best = max(passing) if passing else float("nan")
    best_n = len(fixed_spacing_waypoints(curve, best)) if passing else float("nan")
    return {
        "items_per_km": cm.report.items_per_km,
        "waypoints_per_km": cm.report.waypoints_per_km,
        "fixed_5m_waypoints_per_km": len(fixed_spacing_waypoints(curve, 5.0)) / km,
        "best_fixed_spacing_m": best,
        "best_fixed_waypoints_per_km": best_n / km,
        "seconds": elapsed,
    }


def run(args: argparse.Namespace) -> int:
    params = replace(load_config().mission, rtl_alt_rel_home_m=300.0)
    grid = GridSpec.from_extent(1500.0, 1500.0, 10.0)
    cases, seconds = [], []
    for relief in (float(r) for r in args.reliefs.split(",")):
        terrain = generate_terrain(grid, SyntheticTerrainParams(600.0, relief, 3.8, 600.0), np.random.default_rng(1))
        site = MissionSite(LocalFrame(GeoOrigin(37.1962, -80.578)), terrain, vertical_shift("synthetic"))
        rows = [_one(site, params, seed) for seed in range(args.paths)]
        seconds += [r["seconds"] for r in rows]
        case = {"relief_m": relief, "paths": len(rows)}
        case.update({k: statistics.median(r[k] for r in rows) for k in rows[0] if k != "seconds"})
        cases.append(case)
    print(f"tolerances: lateral {params.lateral_tolerance_m} m, vertical {params.vertical_tolerance_m} m, "
          f"clearance {params.min_clearance_m} m; medians over {args.paths} paths of ~2.4 km")  # fmt: skip
    print(f"{'relief m':>8} {'items/km':>8} {'wps/km':>7} {'fixed 5 m wps/km':>16} {'best fixed':>10} {'wps/km':>7}")
    for c in cases:
        print(f"{c['relief_m']:>8.0f} {c['items_per_km']:>8.1f} {c['waypoints_per_km']:>7.1f} "
              f"{c['fixed_5m_waypoints_per_km']:>16.1f} {c['best_fixed_spacing_m']:>8.0f} m "
              f"{c['best_fixed_waypoints_per_km']:>7.1f}")  # fmt: skip
    result = {
        "cases": cases,
        "lateral_tolerance_m": params.lateral_tolerance_m,
        "vertical_tolerance_m": params.vertical_tolerance_m,
        "min_clearance_m": params.min_clearance_m,
        "seconds_per_path": statistics.median(seconds),
    }
    print(f"conversion time: {result['seconds_per_path']:.3f} s per path (median)")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0
