"""``sar-gcs bench upload``: concurrent upload and verify of 500-item missions to 10 mock vehicles.

Two runs, each with fresh mocks (PX4 and ArduPilot alternating) in a separate process on UDP loopback
and the real MAVSDK (one ``Mavsdk`` instance, one GCS port for all ten): a clean link (target <= 5 s)
and 10 % datagram loss both ways (target: every vehicle completes and verifies, <= 120 s). Transfers
go through ``--transfer`` (default ``direct``: our mission-protocol client; ``mavsdk``: mission_raw).
The missions are synthetic lawnmower surveys (takeoff, speed, camera trigger, waypoints, trigger off,
RTL; ArduPilot: home first), not the planner's output.

JSON keys (a contract): ``vehicles``, ``items_per_vehicle``, ``time_s``, ``time_s_loss10``,
``completed_loss10``; plus ``completed``, ``fence_items``, ``rally_items``, ``loss``, ``discovery_s``,
``discovery_s_loss10``, ``transfer``, ``latency_ms`` (``--latency-ms``: the one-way delay the mocks add to every
datagram, 0 on loopback), ``telemetry`` (``--telemetry``: every vehicle's telemetry followed, as
the daemon does, while the missions are transferred) and ``per_vehicle`` (uav_id, autopilot, and per run ok/reason/
stage/attempts/elapsed_s) for context. ``time_s*`` is the wall time of ``Fleet.upload`` for the whole fleet
(upload and verification), after discovery.
"""

from __future__ import annotations

import argparse
import json
import math
import socket
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from gcs.config.fleet import VehicleConfig
from gcs.config.load import load_config
from gcs.config.uplink import TRANSFERS, UploadOptions
from gcs.mission.items import MavCmd, MavFrame, MissionType, RawItem, VehicleMission
from gcs.uplink.fleet import Fleet
from gcs.uplink.results import VehicleResult
from gcs.uplink.thread import FleetThread
from sitl_mocks.process import MockProcess
from sitl_mocks.spec import FaultSpec, UdpLinkSpec, VehicleSpec

HOME = (37.1962, -80.5780, 600.0)  # the default scenario's origin
LANE_SPACING_M = 20.0
LANE_LENGTH_M = 400.0
EARTH_RADIUS_M = 6_371_000.0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("upload", help="time concurrent upload+verify of 500-item missions to 10 mock vehicles")
    p.add_argument("--vehicles", type=int, default=10)
    p.add_argument("--items", type=int, default=500, help="mission items per vehicle (default 500)")
    p.add_argument("--loss", type=float, default=0.1, help="datagram loss per direction of the lossy run")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--vehicle-timeout-s", type=float, default=300.0, help="bound per vehicle and run")
    p.add_argument(
        "--latency-ms",
        type=_delay_ms,
        default=0.0,
        help="one-way delay the mocks add to every datagram, both directions, in both runs (default 0: loopback)",
    )
    p.add_argument("--skip-loss", action="store_true", help="only the clean run")
    p.add_argument("--transfer", choices=TRANSFERS, default="direct", help="transfer client (default: direct)")
    p.add_argument(
        "--telemetry",
        action="store_true",
        help="follow every vehicle's telemetry during the runs, as the daemon does ([service.telemetry])",
    )
    p.add_argument("--json", type=Path, default=None, help="also write the figures as JSON here")
    p.set_defaults(run=run)


def _delay_ms(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of milliseconds: {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0 ms, got {text!r}")
    return value


Params = tuple[float, float, float, float]
Row = tuple[int, int, Params, float, float, float]  # frame, command, params 1-4, lat deg, lon deg, z m
NO_PARAMS: Params = (0.0, 0.0, 0.0, 0.0)


def survey(uav_id: str, autopilot: str, n_items: int, lane_offset_m: float) -> VehicleMission:
    """A lawnmower survey of exactly ``n_items`` mission items, plus a 4-vertex fence and 2 rally points."""
    lat0, lon0, alt0 = HOME
    head: list[Row] = []
    if autopilot == "ardupilot":
        head.append((MavFrame.GLOBAL, MavCmd.NAV_WAYPOINT, NO_PARAMS, lat0, lon0, alt0))
    head += [
        (MavFrame.GLOBAL_RELATIVE_ALT_INT, MavCmd.NAV_TAKEOFF, (0.0, 0.0, 0.0, math.nan), lat0, lon0, 40.0),
        (MavFrame.MISSION, MavCmd.DO_CHANGE_SPEED, (1.0, 10.0, -1.0, 0.0), 0.0, 0.0, 0.0),
        (MavFrame.MISSION, MavCmd.DO_SET_CAM_TRIGG_DIST, (15.0, 0.0, 1.0, 0.0), 0.0, 0.0, 0.0),
    ]
    tail: list[Row] = [
        (MavFrame.MISSION, MavCmd.DO_SET_CAM_TRIGG_DIST, NO_PARAMS, 0.0, 0.0, 0.0),
        (MavFrame.MISSION, MavCmd.NAV_RETURN_TO_LAUNCH, NO_PARAMS, 0.0, 0.0, 0.0),
    ]
    waypoints = [_lawnmower(i, lane_offset_m) for i in range(n_items - len(head) - len(tail))]
    items = [_item(seq, row) for seq, row in enumerate([*head, *waypoints, *tail])]
    items[0] = replace(items[0], current=1)
    return VehicleMission(uav_id, tuple(items), _fence(), _rally())


def _lawnmower(i: int, lane_offset_m: float) -> Row:
    lane, end = divmod(i, 2)
    north_m = (end if lane % 2 == 0 else 1 - end) * LANE_LENGTH_M
    lat, lon = _offset(north_m, lane_offset_m + lane * LANE_SPACING_M)
    return (MavFrame.GLOBAL_RELATIVE_ALT_INT, MavCmd.NAV_WAYPOINT, (0.0, 2.0, 0.0, math.nan), lat, lon, 40.0)


def _offset(north_m: float, east_m: float) -> tuple[float, float]:
    lat0, lon0, _ = HOME
    lat = lat0 + math.degrees(north_m / EARTH_RADIUS_M)
    lon = lon0 + math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(lat0))))
    return lat, lon


def _item(seq: int, row: Row, mission_type: int = MissionType.MISSION) -> RawItem:
    frame, command, (p1, p2, p3, p4), lat, lon, z = row
    scale = 1.0 if frame == MavFrame.MISSION else 1e7
    return RawItem(seq, frame, command, 0, 1, p1, p2, p3, p4, round(lat * scale), round(lon * scale), z, mission_type)


def _fence() -> tuple[RawItem, ...]:
    corners = [_offset(-500, -500), _offset(-500, 4500), _offset(900, 4500), _offset(900, -500)]
    vertex = MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION
    rows: list[Row] = [(MavFrame.GLOBAL_INT, vertex, (4.0, 0.0, 0.0, 0.0), lat, lon, 0.0) for lat, lon in corners]
    return tuple(_item(i, row, MissionType.FENCE) for i, row in enumerate(rows))


def _rally() -> tuple[RawItem, ...]:
    points = [_offset(50.0 * i, -50.0) for i in range(2)]
    rows: list[Row] = [
        (MavFrame.GLOBAL_RELATIVE_ALT_INT, MavCmd.NAV_RALLY_POINT, NO_PARAMS, lat, lon, 30.0) for lat, lon in points
    ]
    return tuple(_item(i, row, MissionType.RALLY) for i, row in enumerate(rows))


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def fleet_setup(
    n: int, loss: float, seed: int, latency_s: float = 0.0
) -> tuple[list[tuple[VehicleSpec, UdpLinkSpec]], list[VehicleConfig]]:
    port = _free_port()
    specs, vehicles = [], []
    for k in range(n):
        autopilot = "px4" if k % 2 == 0 else "ardupilot"
        uav_id = f"uav{k + 1:02d}"
        faults = FaultSpec(seed=seed * 100 + k, loss_to_vehicle=loss, loss_from_vehicle=loss, latency_s=latency_s)
        spec = VehicleSpec(
            k + 1,
            autopilot,
            name=uav_id,
            faults=faults,
            home_lat_deg=HOME[0],
            home_lon_deg=HOME[1],
            home_alt_amsl_m=HOME[2],
            heartbeat_interval_s=0.5,
        )
        specs.append((spec, UdpLinkSpec(gcs_port=port)))
        vehicles.append(VehicleConfig(uav_id, f"udpin://127.0.0.1:{port}", k + 1, autopilot, 10.0, 1200.0))
    return specs, vehicles


def timed_upload(
    vehicles: list[VehicleConfig],
    missions: dict[str, VehicleMission],
    options: UploadOptions,
    position_rate_hz: float | None = None,
) -> tuple[float, float, dict[str, VehicleResult]]:
    """(discovery s, upload+verify s, results). ``position_rate_hz``: follow the telemetry first (and wait
    until every vehicle's position comes), so that it streams while the missions are transferred."""
    started = time.perf_counter()
    with FleetThread(vehicles, options) as fleet:
        if position_rate_hz is not None:
            _follow(fleet, position_rate_hz, len(vehicles))
        discovered = time.perf_counter()
        results = fleet.call(lambda f: f.upload(missions))
        finished = time.perf_counter()
    return discovered - started, finished - discovered, results


def _follow(fleet: FleetThread, position_rate_hz: float, n: int, timeout_s: float = 10.0) -> None:
    async def follow(f: Fleet) -> None:
        f.follow(position_rate_hz)

    fleet.call(follow)
    deadline = time.monotonic() + timeout_s
    while sum(t.lat_deg is not None for t in fleet.fleet.telemetry().values()) < n and time.monotonic() < deadline:
        time.sleep(0.05)


def one_run(args: argparse.Namespace, loss: float) -> tuple[float, float, dict[str, VehicleResult]]:
    specs, vehicles = fleet_setup(args.vehicles, loss, args.seed, args.latency_ms / 1000.0)
    missions = {v.uav_id: survey(v.uav_id, v.autopilot, args.items, 200.0 * i) for i, v in enumerate(vehicles)}
    app = load_config()
    options = replace(app.uplink, vehicle_timeout_s=args.vehicle_timeout_s, transfer=args.transfer)
    rate_hz = app.service.telemetry.position_rate_hz if args.telemetry else None
    with MockProcess(specs):
        return timed_upload(vehicles, missions, options, rate_hz)


def run(args: argparse.Namespace) -> int:
    print(
        f"upload benchmark: {args.vehicles} mock vehicles (PX4 and ArduPilot alternating) x {args.items} mission "
        f"items (+4 fence, +2 rally), concurrent upload then download-verify, real MAVSDK on UDP loopback "
        f"({args.transfer} transfers, telemetry followed: {'yes' if args.telemetry else 'no'}"
        f"{f', {args.latency_ms:g} ms added each way' if args.latency_ms else ''})"
    )
    clean = one_run(args, 0.0)
    lossy = None if args.skip_loss else one_run(args, args.loss)
    result = _summary(args, clean, lossy)
    print(_table(result, args.loss))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0


def _summary(args: argparse.Namespace, clean: tuple, lossy: tuple | None) -> dict[str, Any]:
    def rows(results: dict[str, VehicleResult]) -> dict[str, dict[str, Any]]:
        return {
            uid: {
                "ok": r.ok,
                "stage": str(r.stage),
                "reason": r.reason,
                "attempts": r.attempts,
                "elapsed_s": round(r.elapsed_s, 3),
            }
            for uid, r in results.items()
        }

    autopilots = {f"uav{k + 1:02d}": ("px4" if k % 2 == 0 else "ardupilot") for k in range(args.vehicles)}
    per_vehicle = {uid: {"autopilot": ap, "clean": rows(clean[2])[uid]} for uid, ap in autopilots.items()}
    out: dict[str, Any] = {
        "vehicles": args.vehicles,
        "items_per_vehicle": args.items,
        "time_s": round(clean[1], 3),
        "completed": sum(r.ok for r in clean[2].values()),
        "time_s_loss10": None,
        "completed_loss10": None,
        "loss": args.loss,
        "fence_items": 4,
        "rally_items": 2,
        "discovery_s": round(clean[0], 3),
        "transfer": args.transfer,
        "telemetry": args.telemetry,
        "latency_ms": args.latency_ms,
    }
    if lossy is not None:
        out.update(
            time_s_loss10=round(lossy[1], 3),
            completed_loss10=sum(r.ok for r in lossy[2].values()),
            discovery_s_loss10=round(lossy[0], 3),
        )
        for uid, row in rows(lossy[2]).items():
            per_vehicle[uid]["loss10"] = row
    out["per_vehicle"] = per_vehicle
    return out


def _cell(row: dict[str, Any] | None) -> str:
    if row is None:
        return "-"
    if row["ok"]:
        return f"ok {row['elapsed_s']:6.1f} s, {row['attempts']:2d} transfers"
    return f"FAILED {row['stage']}: {row['reason']} ({row['attempts']} transfers, {row['elapsed_s']:.1f} s)"


def _table(result: dict[str, Any], loss: float) -> str:
    lines = [f"{'vehicle':<8} {'autopilot':<10} {'clean':<28} {f'{loss:.0%} loss both ways'}"]
    for uid, row in result["per_vehicle"].items():
        lines.append(f"{uid:<8} {row['autopilot']:<10} {_cell(row['clean']):<28} {_cell(row.get('loss10'))}")
    n = result["vehicles"]
    lines.append(f"clean: {result['completed']}/{n} ok in {result['time_s']:.2f} s (target <= 5 s)")
    if result["time_s_loss10"] is not None:
        lines.append(
            f"{loss:.0%} loss: {result['completed_loss10']}/{n} ok in {result['time_s_loss10']:.1f} s "
            "(target: all, <= 120 s)"
        )
    return "\n".join(lines)
