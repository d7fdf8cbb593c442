"""Mock fleets on UDP loopback and small plans, for the uplink tests (real MAVSDK, real sockets)."""

from __future__ import annotations

import asyncio
import math
import socket
from collections.abc import Coroutine, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, replace
from typing import Any, TypeVar

from gcs.config.fleet import VehicleConfig
from gcs.config.load import load_config
from gcs.mission.items import MavCmd, MavFrame, MissionType, RawItem, VehicleMission
from sitl_mocks.items import Item
from sitl_mocks.runner import MockRunner
from sitl_mocks.spec import FaultSpec, UdpLinkSpec, VehicleSpec

T = TypeVar("T")
HOME = (47.3977419, 8.5455938, 488.0)
FAST = replace(
    load_config().uplink,
    discovery_timeout_s=5.0,
    retry_delay_s=0.1,
    reconnect_timeout_s=1.0,
    link_silence_timeout_s=5.0,
)


@dataclass(frozen=True)
class MockCraft:
    uav_id: str
    system_id: int
    autopilot: str
    faults: FaultSpec = FaultSpec()
    mission_capacity: int = 1000
    with_mock: bool = True  # False: configured in the fleet, but nothing answers
    mock_flavour: str = ""  # a mock of another autopilot than configured
    time_scale: float = 1.0


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def mock_fleet(crafts: Sequence[MockCraft]) -> Iterator[tuple[MockRunner, list[VehicleConfig]]]:
    """Mocks sending to one GCS port, and the matching fleet configuration (all on one udpin URL)."""
    port = free_udp_port()
    url = f"udpin://127.0.0.1:{port}"
    specs = [
        (
            VehicleSpec(
                c.system_id,
                c.mock_flavour or c.autopilot,
                name=c.uav_id,
                faults=c.faults,
                mission_capacity=c.mission_capacity,
                heartbeat_interval_s=0.25,
                time_scale=c.time_scale,
                home_lat_deg=HOME[0],
                home_lon_deg=HOME[1],
                home_alt_amsl_m=HOME[2],
            ),
            UdpLinkSpec(gcs_port=port),
        )
        for c in crafts
        if c.with_mock
    ]
    vehicles = [VehicleConfig(c.uav_id, url, c.system_id, c.autopilot, 8.0, 1200.0) for c in crafts]
    with MockRunner(specs) as runner:
        yield runner, vehicles


def waypoint(seq: int, index: int, current: int = 0) -> RawItem:
    return RawItem(
        seq,
        MavFrame.GLOBAL_RELATIVE_ALT_INT,
        MavCmd.NAV_WAYPOINT,
        current,
        1,
        0.0,
        2.0,
        0.0,
        math.nan,
        round(HOME[0] * 1e7) + 900 * index,
        round(HOME[1] * 1e7) + 450 * (index % 3),
        30.0 + 0.25 * index,
    )


def mission_items(autopilot: str, n_waypoints: int) -> tuple[RawItem, ...]:
    """A survey-like mission: (ArduPilot: home at seq 0,) takeoff, speed, waypoints, RTL."""
    items: list[RawItem] = []
    if autopilot == "ardupilot":
        items.append(
            RawItem(
                0,
                MavFrame.GLOBAL,
                MavCmd.NAV_WAYPOINT,
                0,
                1,
                0,
                0,
                0,
                0,
                round(HOME[0] * 1e7),
                round(HOME[1] * 1e7),
                HOME[2],
            )
        )
    items.append(
        RawItem(
            len(items),
            MavFrame.GLOBAL_RELATIVE_ALT_INT,
            MavCmd.NAV_TAKEOFF,
            0,
            1,
            0,
            0,
            0,
            math.nan,
            round(HOME[0] * 1e7),
            round(HOME[1] * 1e7),
            30.0,
        )
    )
    items.append(RawItem(len(items), MavFrame.MISSION, MavCmd.DO_CHANGE_SPEED, 0, 1, 1.0, 12.0, -1.0, 0, 0, 0, 0))
    first = len(items)
    items.extend(waypoint(first + i, i) for i in range(n_waypoints))
    items.append(RawItem(len(items), MavFrame.MISSION, MavCmd.NAV_RETURN_TO_LAUNCH, 0, 1, 0, 0, 0, 0, 0, 0, 0))
    items[0] = replace(items[0], current=1)
    return tuple(items)


def fence_items(n: int = 4) -> tuple[RawItem, ...]:
    lat, lon = round(HOME[0] * 1e7), round(HOME[1] * 1e7)
    corners = [
        (lat - 20000, lon - 20000),
        (lat - 20000, lon + 20000),
        (lat + 20000, lon + 20000),
        (lat + 20000, lon - 20000),
    ][:n]
    return tuple(
        RawItem(
            i,
            MavFrame.GLOBAL_INT,
            MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION,
            0,
            1,
            float(n),
            0,
            0,
            0,
            x,
            y,
            0.0,
            MissionType.FENCE,
        )
        for i, (x, y) in enumerate(corners)
    )


def rally_items(n: int = 2) -> tuple[RawItem, ...]:
    lat, lon = round(HOME[0] * 1e7), round(HOME[1] * 1e7)
    return tuple(
        RawItem(
            i,
            MavFrame.GLOBAL_RELATIVE_ALT_INT,
            MavCmd.NAV_RALLY_POINT,
            0,
            1,
            0,
            0,
            0,
            0,
            lat + 3000 * i,
            lon,
            25.0,
            MissionType.RALLY,
        )
        for i in range(n)
    )


def plan(uav_id: str, autopilot: str, n_waypoints: int = 6, fence: int = 4, rally: int = 2) -> VehicleMission:
    return VehicleMission(
        uav_id, mission_items(autopilot, n_waypoints), fence_items(fence) if fence else (), rally_items(rally)
    )


def stored(runner: MockRunner, system_id: int, mission_type: int) -> list[Item]:
    return runner.inspect(system_id, lambda v: v.store.items(mission_type))


def holds(runner: MockRunner, system_id: int, autopilot: str, mission: VehicleMission) -> bool:
    """Whether the mock stores exactly the plan (positions, commands, altitudes), home excepted."""
    for kind, sent in ((0, mission.mission), (1, mission.fence), (2, mission.rally)):
        got = stored(runner, system_id, kind)
        if len(got) != len(sent):
            return False
        for want, have in zip(sent, got, strict=True):
            if kind == 0 and autopilot == "ardupilot" and want.seq == 0:
                continue
            same = (want.seq, want.command, want.x, want.y) == (have.seq, have.command, have.x, have.y)
            if not same or abs(want.z - have.z) > 0.006:
                return False
    return True


def run(coro: Coroutine[Any, Any, T], timeout_s: float = 100.0) -> T:
    async def bounded() -> T:
        return await asyncio.wait_for(coro, timeout_s)

    return asyncio.run(bounded())
