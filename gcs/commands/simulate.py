"""``sar-gcs simulate``: run the world model (terrain, lost-person Monte Carlo, searchers) for a scenario."""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from gcs.config.load import DEFAULT_SCENARIO, AppConfig, load_config
from gcs.planning.world import build_scenario, make_lost_person_model, world_params
from gcs.progress import ConsoleProgress
from planner.scenario import Scenario
from planner.world import StageProgress, WorldModel, simulate_world


@dataclass(frozen=True)
class WorldRun:
    """World models of one scenario, one per lost-person model, sharing terrain and searchers."""

    config: AppConfig
    worlds: dict[str, WorldModel]

    @property
    def primary(self) -> WorldModel:
        return self.worlds[self.config.scenario.lost_person.model]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("simulate", help="simulate lost persons and searchers for a scenario; write pictures")
    add_world_arguments(p)
    p.add_argument("--out", type=Path, default=Path("out/simulate"), help="output directory")
    p.set_defaults(run=run)


def add_world_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO, help="scenario TOML (default paper.toml)")
    p.add_argument("--config", type=Path, action="append", default=[], help="extra TOML merged over it")
    p.add_argument("--models", default="configured", help="lost-person models: 'configured', 'all' or a comma list")
    p.add_argument("--walkers", type=int, default=None, help="override lost_person.walkers")
    p.add_argument("--seed", type=int, default=None, help="override lost_person.seed")


def run(args: argparse.Namespace) -> int:
    result = run_world(args)
    write_world_outputs(result, args.out)
    print(summary(result, args.out))
    return 0


def run_world(args: argparse.Namespace) -> WorldRun:
    """Load the configuration named by ``args`` and simulate each requested lost-person model."""
    config = load_config(args.scenario, *args.config)
    cfg = config.scenario
    lp = cfg.lost_person
    lp = replace(lp, walkers=args.walkers or lp.walkers, seed=lp.seed if args.seed is None else args.seed)
    cfg = replace(cfg, lost_person=lp)
    config = replace(config, scenario=cfg)
    names = _model_names(args.models, cfg.lost_person.model, cfg.lost_person.ring is not None)
    progress = ConsoleProgress()
    progress("terrain", 0.0)
    result = simulate_models(config, build_scenario(cfg), names, progress)
    progress.close()
    return result


def simulate_models(
    config: AppConfig, scenario: Scenario, names: list[str], progress: StageProgress | None = None
) -> WorldRun:
    """The world model of ``scenario`` for each lost-person model in ``names`` (searchers simulated once)."""
    cfg = config.scenario
    params = world_params(cfg.lost_person, cfg.searchers)
    worlds: dict[str, WorldModel] = {}
    for name in names:
        model = make_lost_person_model(replace(cfg.lost_person, model=name))
        rng = np.random.default_rng(cfg.lost_person.seed)
        tracks = next(iter(worlds.values())).searcher_tracks if worlds else None
        worlds[name] = simulate_world(scenario, model, params, rng, progress, tracks)
    return WorldRun(config, worlds)


def _model_names(spec: str, configured: str, ring_available: bool) -> list[str]:
    if spec == "configured":
        return [configured]
    if spec == "all":
        return ["dynamic", "ring"] if ring_available else ["dynamic"]
    names = [s.strip() for s in spec.split(",") if s.strip()]
    for name in names:
        if name not in ("dynamic", "ring"):
            raise SystemExit(f"unknown lost-person model {name!r}; use dynamic or ring")
    return names


def write_world_outputs(result: WorldRun, out: Path) -> None:
    from gcs.outputs.plots import plot_heatmaps, plot_terrain_and_searchers  # matplotlib only when drawing

    out.mkdir(parents=True, exist_ok=True)
    world = result.primary
    plot_terrain_and_searchers(world.scenario, world.searcher_tracks, out / "terrain_searchers.png")
    heatmaps = {name: w.heatmap for name, w in result.worlds.items()}
    plot_heatmaps(world.scenario, heatmaps, world.searcher_tracks, out / "heatmap.png")
    (out / "world.json").write_text(json.dumps(world_summary(result), indent=2) + "\n")


def world_summary(result: WorldRun) -> dict[str, Any]:
    world = result.primary
    s = world.scenario
    elev = s.terrain.elevation_amsl_m
    return {
        "scenario": s.name,
        "grid": {"n_x": s.grid.n_x, "n_y": s.grid.n_y, "resolution_m": s.grid.resolution_m},
        "terrain_m_amsl": {"min": float(elev.min()), "max": float(elev.max())},
        "lost_person": {
            name: {
                "walkers": w.walkers.n_walkers,
                "outside_mass_at_search_start": w.heatmap.outside_mass,
                "time_s": w.lost_person_time_s,
            }
            for name, w in result.worlds.items()
        },
        "searchers": [
            {
                "searcher_id": t.searcher_id,
                "sector_id": t.sector_id,
                "length_m": t.length_m,
                "duration_s": float(t.times_s[-1]),
                "completed": t.completed,
            }
            for t in world.searcher_tracks
        ],
        "searchers_time_s": world.searchers_time_s,
    }


def summary(result: WorldRun, out: Path) -> str:
    info = world_summary(result)
    world = result.primary
    lines = [
        f"scenario {info['scenario']}: {info['grid']['n_x']} x {info['grid']['n_y']} cells of "
        f"{info['grid']['resolution_m']:g} m, terrain {info['terrain_m_amsl']['min']:.0f}-"
        f"{info['terrain_m_amsl']['max']:.0f} m AMSL, search {world.scenario.timing.search_start_s:.0f}-"
        f"{world.scenario.timing.search_end_s:.0f} s after the LKP",
    ]
    for name, lp in info["lost_person"].items():
        lines.append(
            f"  lost person [{name}]: {lp['walkers']} walkers in {lp['time_s']:.2f} s, "
            f"{lp['outside_mass_at_search_start']:.1%} outside the area at search start"
        )
    for t in info["searchers"]:
        state = "reached exit" if t["completed"] else "DID NOT FINISH"
        lines.append(f"  searcher {t['searcher_id']}: {t['length_m']:.0f} m in {t['duration_s'] / 60:.1f} min, {state}")
    lines.append(f"  searchers simulated in {info['searchers_time_s']:.2f} s")
    lines.append(f"  wrote {out}/terrain_searchers.png, {out}/heatmap.png, {out}/world.json")
    return "\n".join(lines)
