"""The demo as the real thing: the command-post daemon, a mock fleet and a client, all on loopback.

:func:`run_demo` starts ``sar-gcs serve``'s daemon (Zenoh on a free loopback port, state under
``<out>/daemon``) and mock autopilots (one PX4, two ArduPilot, real UDP) from :mod:`sitl_mocks`, puts the
embedded scenario's DEM tile, sector assignments, no-fly zones, LKP and vehicle registrations over Zenoh,
requests a plan, uploads it, checks item by item that every vehicle holds what the daemon converted for it,
writes the plan, pictures, ``.plan`` files, KML and a fleet config to ``<out>``, judges the plan with the
evaluator (the ``sar-gcs bench paper`` row), and shuts everything down.
"""

from __future__ import annotations

import argparse
import logging
import socket
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from gcs.commands.mock_fleet import mock_fleet_for
from gcs.config.fleet import VehicleConfig
from gcs.config.load import AppConfig, load_config
from gcs.errors import GcsError
from gcs.geo.dem import write_terrain_geotiff
from gcs.geo.geodetic import LocalFrame
from gcs.outputs.plan_geojson import write_plan
from gcs.planning.evaluation import evaluation_people
from gcs.planning.world import build_scenario, planning_inputs
from gcs.service.client import Client
from gcs.service.daemon import Daemon
from gcs.service.embedded import RunningDaemon
from gcs.service.scenario_inputs import scenario_inputs
from gcs.web.browser import browser_missing, screenshot
from gcs.web.server import WebServer
from planner.context import make_context
from planner.evaluate import Evaluation, evaluate, searcher_timed_track
from planner.pipeline import paths_risk
from planner.plan import TimedTrack
from planner.scenario import Scenario, UavSpec
from planner.sortie import sortie_length_budget_m
from planner.world import WorldModel
from sitl_mocks.runner import MockRunner
from sitl_mocks.spec import UdpLinkSpec, VehicleSpec

logger = logging.getLogger(__name__)

INCIDENT = "demo"
# (uav_id, MAVLink system id, autopilot): the embedded scenario's three UAVs
CRAFT = (("uav1", 1, "px4"), ("uav2", 2, "ardupilot"), ("uav3", 3, "ardupilot"))
Progress = Callable[[str], None]


@dataclass(frozen=True)
class DemoResult:
    document: dict[str, Any]
    upload: dict[str, Any]
    held_items: dict[str, int]
    row: dict[str, float]
    files: tuple[Path, ...]


def free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def demo_fleet(app: AppConfig, udp_port: int) -> tuple[VehicleConfig, ...]:
    """The scenario's UAVs as vehicles on one UDP port, with the scenario's limits; endurance chosen so that the
    daemon's length budget (from air time, with ``[uav] reserve_fraction``, in the wind) is the scenario's."""
    cfg = app.scenario
    team = cfg.uav_team
    ref_alt_agl_m = 0.5 * (team.alt_min_agl_m + team.alt_max_agl_m)  # as planner.sortie.with_sortie_budgets
    uavs = {u.uav_id: u for u in team.uavs}
    fleet = []
    for uav_id, sysid, autopilot in CRAFT:
        u = uavs[uav_id]

        def budget_m(endurance_s: float, spec: UavSpec = u) -> float:
            reserve = cfg.uav_defaults.reserve_fraction
            flying = replace(spec, path_length_budget_m=float("inf"), endurance_s=endurance_s, reserve_fraction=reserve)
            return sortie_length_budget_m(flying, cfg.wind, ref_alt_agl_m)

        # the budget is affine in the endurance (planner.flight's bound): two points give the one that fits
        e1, e2 = 1000.0, 2000.0
        b1, b2 = budget_m(e1), budget_m(e2)
        target_m = sortie_length_budget_m(u, cfg.wind, ref_alt_agl_m)  # the scenario's own budget
        endurance_s = e1 + (target_m - b1) * (e2 - e1) / (b2 - b1)
        url = f"udpin://127.0.0.1:{udp_port}"
        fleet.append(VehicleConfig(uav_id, url, sysid, autopilot, u.speed_m_s, endurance_s, u.limits))
    return tuple(fleet)


def mock_specs(
    app: AppConfig, fleet: tuple[VehicleConfig, ...], scenario: Scenario, udp_port: int
) -> list[tuple[VehicleSpec, UdpLinkSpec]]:
    """One mock autopilot per vehicle, standing (home) at the vehicle's launch point on the terrain, flying at
    the ``[mock_fleet]`` time scale (the table is checked as ``sar-gcs mock-fleet`` checks it)."""
    time_scale = mock_fleet_for(app.mock_fleet, fleet).time_scale
    frame = LocalFrame(scenario.origin)
    starts = {u.uav_id: u.start_enu_m for u in scenario.uav_team.uavs}
    specs = []
    for v in fleet:
        start = starts[v.uav_id]
        lon, lat = frame.to_wgs84_deg(start[None, :])[0]
        ground_m = float(scenario.terrain.elevation_at(start[None, :])[0])
        spec = VehicleSpec(
            v.system_id,
            v.autopilot,
            name=v.uav_id,
            home_lat_deg=float(lat),
            home_lon_deg=float(lon),
            home_alt_amsl_m=ground_m,
            time_scale=time_scale,
            default_speed_m_s=v.speed_m_s,
        )
        specs.append((spec, UdpLinkSpec(gcs_port=udp_port)))
    return specs


def daemon_config(paths: tuple[Path, ...], out: Path, zenoh_port: int) -> AppConfig:
    ep = f"tcp/127.0.0.1:{zenoh_port}"
    overrides = {
        "service": {
            "daemon_id": "demo",
            "incidents": [INCIDENT],
            "data_dir": str(out / "daemon"),
            "prepare_debounce_s": 0.05,
        },
        "zenoh": {"mode": "router", "listen": [ep], "connect": []},
        "client": {"connect": [ep], "incident": INCIDENT, "timeout_s": 600.0, "ack_timeout_s": 30.0},
        "http": {"listen": "127.0.0.1:0"},  # the live map, for map.png
    }
    return load_config(*paths, overrides=overrides)


def run_demo(paths: tuple[Path, ...], out: Path, time_limit_s: float | None, say: Progress) -> DemoResult:
    """See the module docstring. ``paths``: the scenario file first, then extra TOML."""
    _clean(out)
    udp_port = free_udp_port()
    app = daemon_config(paths, out, free_tcp_port())
    fleet = demo_fleet(app, udp_port)
    scenario = build_scenario(app.scenario)
    web = WebServer(app.http)
    with (
        MockRunner(mock_specs(app, fleet, scenario, udp_port)) as mocks,
        RunningDaemon(Daemon(app), companions=[web]) as running,
    ):
        flavours = ", ".join(f"{u} ({a})" for u, _, a in CRAFT)
        say(
            f"daemon {app.service.daemon_id} on {app.zenoh.listen[0]}, map on {web.url}/; mock vehicles {flavours} "
            f"on udp {udp_port}"
        )
        with Client.open(app.client) as client:
            client.wait_for_daemon(30.0, owner=True)
            items = scenario_inputs(app.scenario, fleet, scenario.terrain)
            acks = client.put_many(items)
            kinds = ", ".join(sorted({i.kind for i in items}))
            say(f"put {len(acks)} inputs over Zenoh ({kinds}): all stored and acknowledged")
            say("planning ...")
            document = client.plan(time_limit_s=time_limit_s, timeout_s=600.0)
            plan_id = document["properties"]["plan_id"]
            props = document["properties"]
            say(
                f"plan {plan_id} (method {props['method']}, planned in {props['planning_time_s']:.1f} s): risk "
                f"{props['risk_pct_of_no_uav']:.1f} % of the no-UAV risk"
            )
            upload = client.upload(plan_id, timeout_s=300.0)
            say(
                "uploaded: "
                + ", ".join(f"{u} {'ok' if r['ok'] else 'FAILED'}" for u, r in sorted(upload["results"].items()))
            )
            held = verify_fleet(client, mocks, plan_id)
            say("the vehicles hold the plan: " + ", ".join(f"{u} {n} items" for u, n in held.items()))
        map_png = map_screenshot(web.url + "/", out / "map.png", say)
        terrain = running.daemon.store.plan_terrain(plan_id)
    if terrain is None:
        raise GcsError(f"plan {plan_id} was stored without its terrain")
    files = write_outputs(app, fleet, document, replace(scenario, terrain=terrain), out) + map_png
    world = _world(app, scenario)
    row = bench_row(app, world, document)
    plot_outputs(app, world, document, out)
    return DemoResult(document, upload, held, row, files)


def map_screenshot(url: str, path: Path, say: Progress) -> tuple[Path, ...]:
    """``map.png``: the live map in headless Chromium; skipped, with the reason said, where no browser can run."""
    why = browser_missing()
    if why is None:
        try:
            first_paint_ms = screenshot(url, path)
        except Exception as err:  # a browser that fails must not fail the demo
            why = f"{type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''}"
        else:
            say(f"map.png: the live map ({url}) in headless Chromium, drawn {first_paint_ms:.0f} ms after navigation")
            return (path,)
    say(f"map screenshot skipped: {why}")
    return ()


def _clean(out: Path) -> None:
    """Start from an empty daemon state (the demo's incident is planned afresh)."""
    state = out / "daemon"
    if state.is_dir():
        for f in state.iterdir():
            f.unlink()


def verify_fleet(client: Client, mocks: MockRunner, plan_id: str) -> dict[str, int]:
    """Every vehicle holds exactly the mission the daemon converted for it (ArduPilot's item 0 is its home)."""
    held: dict[str, int] = {}
    for uav_id, sysid, autopilot in CRAFT:
        sent = client.mission(uav_id, plan_id)["mission"]
        items = mocks.inspect(sysid, lambda v: v.store.items(0))
        first = 1 if autopilot == "ardupilot" else 0
        if [(i.command, i.x, i.y) for i in items[first:]] != [(s["command"], s["x"], s["y"]) for s in sent[first:]]:
            raise GcsError(f"{uav_id} does not hold plan {plan_id}: {len(items)} items vs {len(sent)} sent")
        held[uav_id] = len(items)
    return held


def write_outputs(
    app: AppConfig, fleet: tuple[VehicleConfig, ...], document: dict[str, Any], scenario: Scenario, out: Path
) -> tuple[Path, ...]:
    """plan.geojson, terrain.tif, fleet.toml, then the QGC ``.plan`` files, KML and summary of ``sar-gcs mission``."""
    from gcs.commands import mission

    out.mkdir(parents=True, exist_ok=True)
    write_plan(out / "plan.geojson", document)
    frame = LocalFrame(scenario.origin)
    write_terrain_geotiff(out / "terrain.tif", scenario.terrain, frame)
    fleet_toml = out / "fleet.toml"  # `sar-gcs mock-fleet --config out/demo/fleet.toml` recreates the mocks
    fleet_toml.write_text(
        "".join(
            f'[[fleet]]\nuav_id = "{v.uav_id}"\nconnection_url = "{v.connection_url}"\nsystem_id = {v.system_id}\n'
            f'autopilot = "{v.autopilot}"\nspeed_m_s = {v.speed_m_s}\nendurance_s = {v.endurance_s}\n\n'
            for v in fleet
        )
    )
    args = argparse.Namespace(
        plan=out / "plan.geojson", config=[*app.source_paths, fleet_toml], out=out, autopilot="px4", no_verify=False
    )
    mission.run(args)
    names = ["plan.geojson", "terrain.tif", "fleet.toml", *(mission.plan_file_name(v.uav_id) for v in fleet)]
    return tuple(out / n for n in (*names, mission.KML_FILE, mission.SUMMARY_FILE))


def _world(app: AppConfig, scenario: Scenario) -> WorldModel:
    """The planner's world for this incident (seeded, so the same as the daemon's)."""
    from gcs.planning.run import plan_world

    return plan_world(planning_inputs(app.scenario, scenario.terrain))


def uav_tracks(document: dict[str, Any], frame: LocalFrame) -> tuple[list[str], list[TimedTrack], list[np.ndarray]]:
    """From the plan document: ids, timed tracks (times since the search start) and ``[x, y, z_amsl]`` polylines."""
    ids, tracks, polylines = [], [], []
    for f in document["features"]:
        props = f["properties"]
        if props.get("kind") != "uav_path":
            continue
        coords = np.asarray(f["geometry"]["coordinates"], dtype=np.float64)
        xy = frame.to_enu_m(coords[:, 0], coords[:, 1])
        ids.append(props["uav_id"])
        tracks.append(TimedTrack(np.asarray(props["times_s"]), xy, np.asarray(props["alt_agl_m"])))
        polylines.append(np.column_stack([xy, coords[:, 2]]))
    return ids, tracks, polylines


def bench_row(app: AppConfig, world: WorldModel, document: dict[str, Any]) -> dict[str, float]:
    """The plan's ``sar-gcs bench paper`` row, judged on people from the evaluation model."""
    s = world.scenario
    _, tracks, _ = uav_tracks(document, LocalFrame(s.origin))
    setup = evaluation_people(app, world, app.evaluation.seed)
    ev: Evaluation = evaluate(
        tracks,
        [searcher_timed_track(t) for t in world.searcher_tracks],
        setup.people,
        world.heatmap,
        s.timing.search_start_s,
        s.timing.search_duration_s,
        app.evaluation.detection,
        np.random.default_rng(app.evaluation.seed + 7919),
    )
    props = document["properties"]
    other = "paper" if app.planner.risk.kind == "weighted" else "weighted"
    ctx_other = make_context(world, replace(app.planner, risk=replace(app.planner.risk, kind=other)))
    curves = [
        np.asarray(f["properties"]["control_points_enu_agl_m"], dtype=np.float64)
        for f in document["features"]
        if f["properties"].get("kind") == "uav_path"
    ]
    return {
        "risk_pct_of_no_uav": float(props["risk_pct_of_no_uav"]),
        f"{other}_risk_pct_of_no_uav": 100.0 * paths_risk(ctx_other, curves) / ctx_other.risk_model.no_uav_risk,
        "pos": ev.pos,
        "found_pct": ev.found_pct,
        "found_by_uav_pct": ev.found_by_uav_pct,
        "mean_time_to_find_s": ev.mean_time_to_find_s,
        "expected_time_to_find_s": ev.expected_time_to_find_s,
        "planning_time_s": float(props["planning_time_s"]),
        "flight_length_m": float(
            sum(
                f["properties"].get("length_m", 0.0)
                for f in document["features"]
                if f["properties"].get("kind") == "uav_path"
            )
        ),
    }


def plot_outputs(app: AppConfig, world: WorldModel, document: dict[str, Any], out: Path) -> None:
    """plan.png (heatmap, searchers, UAV paths), plan3d.png (the paths over the terrain), and the world
    model's pictures: terrain_searchers.png (the paper's Fig. 2) and heatmap.png (Fig. 4a, both models)."""
    from gcs.commands.simulate import simulate_models, write_world_outputs
    from gcs.outputs.plots import plot_plan, plot_plan_3d

    names = ["dynamic", "ring"] if app.scenario.lost_person.ring is not None else [app.scenario.lost_person.model]
    write_world_outputs(simulate_models(app, world.scenario, names), out)

    s = world.scenario
    ids, tracks, polylines = uav_tracks(document, LocalFrame(s.origin))
    dense = [np.column_stack([t.positions_enu_m, t.alt_agl_m]) for t in tracks]
    props = document["properties"]
    title = f"{s.name}: plan {props['plan_id']} ({props['method']}), risk {props['risk_pct_of_no_uav']:.1f} % of no-UAV"
    plot_plan(s, world.heatmap, world.searcher_tracks, dense, ids, title, out / "plan.png")
    plot_plan_3d(s, polylines, ids, out / "plan3d.png")
