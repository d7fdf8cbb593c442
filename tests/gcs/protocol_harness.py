"""The direct client's protocol machines against the mock autopilots, in memory, on a simulated clock.

``drive`` runs one machine as ``gcs.uplink.direct`` does over MAVSDK (messages in, sends out, its timer
when the deadline passes), but over ``sitl_mocks.memory.MemoryLink``: no sockets, no threads, and the
clock is the link's, so a transfer of many simulated seconds takes milliseconds and the seeded faults
give the same run every time.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from gcs.mission.items import RawItem
from gcs.uplink.protocol import Machine
from gcs.uplink.protocol_download import DownloadMachine
from gcs.uplink.protocol_upload import UploadMachine
from gcs.uplink.retry import ProtocolTiming, RetryTimer
from gcs.uplink.wire import GCS_SYSTEM_ID, Msg, Transfer
from sitl_mocks.dialect import MAVLinkMessage
from sitl_mocks.dialect import mavlink as m
from sitl_mocks.memory import MemoryLink
from sitl_mocks.spec import FaultSpec, VehicleSpec
from sitl_mocks.vehicle import MockVehicle
from tests.gcs.uplink_support import HOME

STEP_S = 0.002


def vehicle(flavour: str, faults: FaultSpec | None = None, system_id: int = 1, **kw: Any) -> MockVehicle:
    spec = VehicleSpec(
        system_id,
        flavour,
        faults=faults if faults is not None else FaultSpec(),
        home_lat_deg=HOME[0],
        home_lon_deg=HOME[1],
        home_alt_amsl_m=HOME[2],
        **kw,
    )
    return MockVehicle(spec)


def memory_link(*vehicles: MockVehicle) -> MemoryLink:
    return MemoryLink(*vehicles, step_s=STEP_S)


def to_pymavlink(msg: Msg, target: int) -> MAVLinkMessage:
    cls = getattr(m, f"MAVLink_{msg.name.lower()}_message")
    fields = {k: (math.nan if v is None else v) for k, v in msg.fields.items()}
    return cls(target_system=target, target_component=1, **fields)


def from_pymavlink(msg: MAVLinkMessage) -> Msg:
    fields = msg.to_dict()
    fields.pop("mavpackettype", None)
    return Msg(msg.get_type(), fields)


class Run:
    """One machine driven over a MemoryLink; ``sent`` keeps what the GCS sent, by message name."""

    def __init__(self, link: MemoryLink, machine: Machine, target: int = 1) -> None:
        self.link, self.machine, self.target = link, machine, target
        self.sent: list[tuple[float, Msg]] = []  # (simulated time, message) of every GCS send
        self.started_s = link.now_s

    def send(self, out: Sequence[Msg]) -> None:
        for msg in out:
            self.sent.append((self.link.now_s, msg))
            self.link.send(to_pymavlink(msg, self.target))

    def go(self, limit_s: float = 120.0) -> Transfer:
        self.send(self.machine.start(self.link.now_s))
        return self.resume(limit_s)

    def resume(self, limit_s: float) -> Transfer:
        """Run for up to ``limit_s`` simulated seconds more, or until the machine is done."""
        machine, link = self.machine, self.link
        end_s = link.now_s + limit_s
        while machine.outcome is None and link.now_s < end_s - 1e-9:
            for msg in link.run(STEP_S):
                if msg.get_srcSystem() == self.target and getattr(msg, "target_system", 0) in (0, GCS_SYSTEM_ID):
                    self.send(machine.on_message(from_pymavlink(msg), link.now_s))
            self.send(machine.on_timer(link.now_s))
        return machine.outcome if machine.outcome is not None else Transfer("HARNESS_LIMIT")

    @property
    def elapsed_s(self) -> float:
        return self.link.now_s - self.started_s

    def count(self, name: str) -> int:
        return sum(1 for _, msg in self.sent if msg.name == name)


def upload(
    link: MemoryLink, items: Sequence[RawItem], autopilot: str, timer: RetryTimer | None = None, mission_type: int = 0
) -> Run:
    timer = timer if timer is not None else RetryTimer(ProtocolTiming())
    run = Run(link, UploadMachine(items, mission_type, autopilot, timer))
    run.go()
    return run


def download(link: MemoryLink, autopilot: str, timer: RetryTimer | None = None, mission_type: int = 0) -> Run:
    timer = timer if timer is not None else RetryTimer(ProtocolTiming())
    run = Run(link, DownloadMachine(mission_type, autopilot, timer))
    run.go()
    return run
