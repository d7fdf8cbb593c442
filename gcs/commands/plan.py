"""``sar-gcs plan``: plan the UAV team for a scenario and write the plan, pictures and grids."""

from __future__ import annotations

import argparse
from pathlib import Path

from gcs.config.load import DEFAULT_SCENARIO, load_config
from gcs.geo.dem import write_terrain_geotiff
from gcs.geo.geodetic import LocalFrame
from gcs.geo.geotiff import write_grid_geotiff
from gcs.outputs.plan_geojson import plan_document, write_plan
from gcs.planning.run import plan_scenario
from gcs.planning.types import METHODS, PlanOutcome, PlanRequest
from gcs.planning.world import planning_inputs
from gcs.progress import ConsoleProgress


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plan", help="plan UAV paths for a scenario; write plan.geojson, pictures and GeoTIFFs")
    p.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO, help="scenario TOML (default paper.toml)")
    p.add_argument("--config", type=Path, action="append", default=[], help="extra TOML merged over it")
    p.add_argument("--out", type=Path, default=Path("out/plan"), help="output directory")
    p.add_argument("--method", choices=METHODS, default=None, help="planner or baseline (default [planner] method)")
    p.add_argument("--seed", type=int, default=None, help="planner seed (default planner.seed)")
    p.add_argument(
        "--time-limit", type=float, default=None, help="optimiser budget in s (default planner.time_budget_s)"
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    config = load_config(args.scenario, *args.config)
    progress = ConsoleProgress()
    progress("terrain", 0.0)
    inputs = planning_inputs(config.scenario)
    seed = config.planner_seed if args.seed is None else args.seed
    method = config.planner_method if args.method is None else args.method
    request = PlanRequest(seed=seed, time_limit_s=args.time_limit, method=method)
    outcome = plan_scenario(inputs, request, config.planner, progress=progress)
    progress("writing outputs", 0.0)
    write_outputs(outcome, args.out)
    progress.close()
    print(summary(outcome, args.out))
    return 0


def write_outputs(outcome: PlanOutcome, out: Path) -> None:
    """``plan.geojson``, ``plan.png``, ``plan3d.png``, ``heatmap.tif`` and ``terrain.tif`` into ``out``."""
    from gcs.outputs.plots import plot_plan, plot_plan_3d  # matplotlib only when pictures are drawn

    out.mkdir(parents=True, exist_ok=True)
    world, result, scenario = outcome.world, outcome.result, outcome.scenario
    frame = LocalFrame(scenario.origin)
    write_plan(out / "plan.geojson", plan_document(outcome))
    write_grid_geotiff(
        out / "heatmap.tif", scenario.grid, frame, outcome.context.heatmap.probability, "P(lost person in cell)"
    )
    write_terrain_geotiff(out / "terrain.tif", scenario.terrain, frame)
    labels = [p.uav_id for p in result.uav_paths]
    dense = [p.sample(2.0) for p in result.uav_paths]
    title = (
        f"{scenario.name}: {result.method} plan, risk {result.risk_pct_of_no_uav:.1f} % of no-UAV, "
        f"planned in {outcome.planning_time_s:.1f} s"
    )
    plot_plan(scenario, outcome.context.heatmap, world.searcher_tracks, dense, labels, title, out / "plan.png")
    plot_plan_3d(
        scenario, [p.flown_polyline_amsl_m(scenario.terrain) for p in result.uav_paths], labels, out / "plan3d.png"
    )


def summary(outcome: PlanOutcome, out: Path) -> str:
    r = outcome.result
    lines = [
        f"{r.method} plan for {outcome.scenario.name}: risk {r.risk_pct_of_no_uav:.1f} % of no-UAV "
        f"({r.risk:.4g} vs {r.risk_no_uav:.4g}), {r.iterations} iterations, "
        f"{'stopped at the time limit, ' if r.stopped_early else ''}{outcome.planning_time_s:.2f} s",
    ]
    for path, check in zip(r.uav_paths, r.checks, strict=True):
        budget = next(u.path_length_budget_m for u in outcome.scenario.uav_team.uavs if u.uav_id == path.uav_id)
        lines.append(
            f"  {path.uav_id}: {check.length_m:.0f} m of {budget:.0f} m, "
            f"{check.min_alt_agl_m:.0f}-{check.max_alt_agl_m:.0f} m AGL, "
            f"no-fly clearance {check.min_nfz_clearance_m:.1f} m"
        )
    lines.append(f"  wrote {out}/plan.geojson, plan.png, plan3d.png, heatmap.tif, terrain.tif")
    return "\n".join(lines)
