"""Mocks that fly: arm, take off, fly the mission, land and disarm, observed through MAVSDK 4.x over real UDP.

The mission is uploaded with MissionRaw, the vehicle armed with Action and started with MissionRaw, and
everything checked is what MAVSDK's Telemetry and MissionRaw report (the mock is only asked for its air time).
``time_scale`` 20 flies the short mission in about two seconds.
"""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import AsyncIterator, Callable
from typing import Any

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk, System
from mavsdk.asyncio.plugins.action.action import ActionAsync, ActionError
from mavsdk.asyncio.plugins.mission_raw.mission_raw import MissionItem, MissionRawAsync, MissionRawError
from mavsdk.asyncio.plugins.telemetry.telemetry import FlightMode, TelemetryAsync

from sitl_mocks.runner import MockRunner
from sitl_mocks.spec import UdpLinkSpec, VehicleSpec
from tests.gcs.uplink_support import free_udp_port

HOME = (37.1963, -80.5779, 600.0)
TIME_SCALE = 20.0
ENDURANCE_S = 400.0
TAKEOFF_M = 20.0
M_PER_DEG = math.pi / 180 * 6_371_000.0


def offset(north_m: float, east_m: float) -> tuple[float, float]:
    lat, lon, _ = HOME
    return lat + north_m / M_PER_DEG, lon + east_m / (M_PER_DEG * math.cos(math.radians(lat)))


def distance_m(a: tuple[float, float], b: tuple[float, float]) -> float:
    north = (a[0] - b[0]) * M_PER_DEG
    east = (a[1] - b[1]) * M_PER_DEG * math.cos(math.radians(a[0]))
    return math.hypot(north, east)


def raw(seq: int, command: int, where: tuple[float, float] | None, z: float, frame: int = 6) -> MissionItem:
    lat, lon = where if where is not None else (0.0, 0.0)
    return MissionItem(
        seq=seq,
        frame=frame if where is not None else 2,
        command=command,
        current=int(seq == 0),
        autocontinue=1,
        param1=0.0,
        param2=2.0 if command == 16 else 0.0,
        param3=0.0,
        param4=float("nan") if where is not None else 0.0,
        x=round(lat * 1e7),
        y=round(lon * 1e7),
        z=z,
        mission_type=0,
    )


def mission(flavour: str, ending: str) -> tuple[list[MissionItem], tuple[float, float]]:
    """TAKEOFF, three waypoints (one AMSL), then LAND 40 m east of home or RTL; and where it should land."""
    legs: list[tuple[int, tuple[float, float] | None, float, int]] = [
        (22, offset(0, 0), TAKEOFF_M, 6),
        (16, offset(60, 0), TAKEOFF_M, 6),
        (16, offset(60, 60), HOME[2] + 30.0, 5),  # AMSL: 30 m above home
        (16, offset(0, 60), TAKEOFF_M, 6),
    ]
    land_at = offset(0, 40) if ending == "land" else offset(0, 0)
    legs.append((21, land_at, 0.0, 6) if ending == "land" else (20, None, 0.0, 2))
    if flavour == "ardupilot":  # MissionRaw does not add home: item 0 is home
        legs.insert(0, (16, (HOME[0], HOME[1]), HOME[2], 0))
    return [raw(seq, cmd, where, z, frame) for seq, (cmd, where, z, frame) in enumerate(legs)], land_at


async def connect(port: int) -> tuple[Mavsdk, System]:
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
    system = await sdk.first_autopilot(timeout_s=10.0)
    assert system is not None
    return sdk, system


async def collect(stream: AsyncIterator[Any], out: list[Any]) -> None:
    async for value in stream:
        out.append(value)


async def until(predicate: Callable[[], bool], timeout_s: float) -> None:
    end = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < end, "timed out"
        await asyncio.sleep(0.05)


def run_mock(flavour: str) -> tuple[MockRunner, int]:
    port = free_udp_port()
    spec = VehicleSpec(
        1,
        flavour,
        name=flavour,
        home_lat_deg=HOME[0],
        home_lon_deg=HOME[1],
        home_alt_amsl_m=HOME[2],
        default_speed_m_s=10.0,
        time_scale=TIME_SCALE,
        endurance_s=ENDURANCE_S,
        heartbeat_interval_s=0.25,
    )
    return MockRunner([(spec, UdpLinkSpec(gcs_port=port))]).start(), port


async def fly(flavour: str, ending: str) -> None:
    items, land_at = mission(flavour, ending)
    runner, port = run_mock(flavour)
    sdk, system = await connect(port)
    tasks: list[asyncio.Task[None]] = []
    try:
        telemetry, mission_raw = TelemetryAsync(system), MissionRawAsync(system)
        positions: list[Any] = []
        in_air: list[bool] = []
        armed: list[bool] = []
        modes: list[FlightMode] = []
        batteries: list[Any] = []
        progress: list[Any] = []
        streams = [
            (telemetry.subscribe_position(), positions),
            (telemetry.subscribe_in_air(), in_air),
            (telemetry.subscribe_armed(), armed),
            (telemetry.subscribe_flight_mode(), modes),
            (telemetry.subscribe_battery(), batteries),
            (mission_raw.subscribe_mission_progress(), progress),
        ]
        tasks = [asyncio.ensure_future(collect(stream, out)) for stream, out in streams]
        await mission_raw.upload_mission(items)
        await until(lambda: bool(batteries and positions), 5.0)
        assert batteries[-1].remaining_percent == pytest.approx(100.0)
        assert positions[-1].relative_altitude_m == pytest.approx(0.0, abs=0.01)
        await ActionAsync(system).arm()
        await mission_raw.start_mission()
        await until(lambda: any(in_air), 10.0)
        await until(lambda: not in_air[-1] and armed and not armed[-1], 20.0)
        await asyncio.sleep(1.2)  # one more battery report
        # It took off to the takeoff height (30 m above home on the AMSL waypoint) and landed where it should.
        top = max(p.relative_altitude_m for p in positions)
        assert top == pytest.approx(30.0, abs=0.5)
        assert any(abs(p.relative_altitude_m - TAKEOFF_M) < 0.5 for p in positions)
        last = positions[-1]
        assert last.relative_altitude_m == pytest.approx(0.0, abs=0.1)
        assert last.absolute_altitude_m == pytest.approx(HOME[2], abs=0.1)
        assert distance_m((last.latitude_deg, last.longitude_deg), land_at) < 3.0
        # Mission progress counted up through the waypoints.
        currents = [p.current for p in progress]
        assert currents == sorted(currents)
        first = 1 if flavour == "ardupilot" else 0
        assert set(range(first + 1, len(items))) <= set(currents)
        assert FlightMode.MISSION in modes
        if ending == "rtl":
            assert FlightMode.RETURN_TO_LAUNCH in modes or FlightMode.MISSION in modes
        assert not armed[-1] and True in armed
        # The battery fell by air time / endurance.
        air_s = runner.inspect(1, lambda v: v.flight.air_time_s)
        assert air_s > 30.0
        drop = 100.0 - batteries[-1].remaining_percent
        assert drop == pytest.approx(100.0 * air_s / ENDURANCE_S, abs=1.0)
        assert 14.0 < batteries[-1].voltage_v < 16.8
    finally:
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
        sdk.destroy()
        runner.stop()


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
def test_flies_the_mission_and_lands_at_the_land_point(flavour: str) -> None:
    asyncio.run(fly(flavour, "land"))


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
def test_rtl_ending_lands_at_home(flavour: str) -> None:
    asyncio.run(fly(flavour, "rtl"))


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
def test_arm_and_start_without_a_mission_are_refused(flavour: str) -> None:
    async def attempt() -> None:
        runner, port = run_mock(flavour)
        sdk, system = await connect(port)
        try:
            with pytest.raises(ActionError):
                await ActionAsync(system).arm()
            with pytest.raises(MissionRawError):
                await MissionRawAsync(system).start_mission()
            assert not runner.inspect(1, lambda v: v.armed or v.flight.in_air)
        finally:
            sdk.destroy()
            runner.stop()

    asyncio.run(attempt())
