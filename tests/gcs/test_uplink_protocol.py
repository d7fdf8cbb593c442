"""The direct client's mission-protocol machines against the PX4 and ArduPilot mocks (in memory,
simulated clock, seeded faults): losses, fades, NACKs, duplicates, the lost final ACK, stale messages."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from gcs.mission.items import RawItem
from gcs.uplink.compare import compare_plan
from gcs.uplink.protocol import ClearMachine
from gcs.uplink.protocol_download import DownloadMachine
from gcs.uplink.protocol_upload import UploadMachine
from gcs.uplink.retry import ProtocolTiming, RetryTimer
from gcs.uplink.wire import Msg, item_fields, item_from_fields
from sitl_mocks.dialect import mavlink as m
from sitl_mocks.memory import MemoryLink
from sitl_mocks.spec import FaultSpec
from sitl_mocks.vehicle import MockVehicle
from tests.gcs.protocol_harness import Run, download, memory_link, upload, vehicle
from tests.gcs.uplink_support import fence_items, mission_items

FLAVOURS = ["px4", "ardupilot"]
LOSS10 = {"loss_to_vehicle": 0.1, "loss_from_vehicle": 0.1}


def stored(v: MockVehicle, kind: int = 0) -> list[RawItem]:
    return [
        RawItem(i.seq, i.frame, i.command, i.current, i.autocontinue, *(i.param1, i.param2, i.param3, i.param4),
                i.x, i.y, i.z, kind)
        for i in v.store.items(kind)
    ]  # fmt: skip


def holds(v: MockVehicle, items: tuple[RawItem, ...], autopilot: str, kind: int = 0) -> bool:
    return compare_plan(items, stored(v, kind), autopilot, kind) is None


@pytest.mark.parametrize("autopilot", FLAVOURS)
def test_clean_link_upload_and_download_need_no_resend_and_measure_the_round_trip(autopilot: str) -> None:
    v = vehicle(autopilot)
    link, timer = memory_link(v), RetryTimer(ProtocolTiming())
    items = mission_items(autopilot, 96)
    up = upload(link, items, autopilot, timer)
    assert up.machine.outcome is not None and up.machine.outcome.ok and up.machine.resent == 0
    assert up.count("MISSION_ITEM_INT") == len(items) and holds(v, items, autopilot)
    down = download(link, autopilot, timer)
    assert down.machine.outcome is not None and down.machine.outcome.ok and down.machine.resent == 0
    assert compare_plan(items, down.machine.outcome.items, autopilot, 0) is None
    assert down.count("MISSION_ACK") == 2  # the final ACK, twice: PX4 stays busy until it hears one
    assert timer.samples > 150 and timer.timeout_s == ProtocolTiming().item_timeout_min_s


@pytest.mark.parametrize("autopilot", FLAVOURS)
@pytest.mark.parametrize("seed", [1, 2])
def test_10_percent_loss_both_ways_100_items_upload_and_verify(autopilot: str, seed: int) -> None:
    v = vehicle(autopilot, FaultSpec(seed=seed, **LOSS10))
    link, timer = memory_link(v), RetryTimer(ProtocolTiming())
    items = mission_items(autopilot, 96)
    up = upload(link, items, autopilot, timer)
    assert up.machine.outcome is not None
    # ArduPilot answers a repeated last item with ERROR, so a lost final ACK leaves it unconfirmed
    assert up.machine.outcome.result in ("SUCCESS", "UNCONFIRMED") and holds(v, items, autopilot)
    down = download(link, autopilot, timer)
    assert down.machine.outcome is not None and down.machine.outcome.ok
    assert compare_plan(items, down.machine.outcome.items, autopilot, 0) is None
    assert up.elapsed_s + down.elapsed_s < 10.0  # simulated seconds; stop-and-wait at 2 ms round trips
    assert up.machine.resent > 0 and down.machine.resent > 0  # the losses happened, and were mended


@pytest.mark.parametrize("autopilot", FLAVOURS)
def test_a_fade_longer_than_mavsdks_give_up_is_ridden_out_without_flooding(autopilot: str) -> None:
    v = vehicle(autopilot, FaultSpec(blackout_after_items=30, blackout_s=4.0))
    items = mission_items(autopilot, 60)
    run = upload(memory_link(v), items, autopilot)
    assert run.machine.outcome is not None and run.machine.outcome.ok and holds(v, items, autopilot)
    assert 4.0 < run.elapsed_s < 5.5
    assert run.machine.resent < 30  # backed off towards item_timeout_max_s while nothing came back


def test_a_fade_longer_than_px4_waits_ends_in_its_refusal_not_in_success() -> None:
    v = vehicle("px4", FaultSpec(blackout_after_items=10, blackout_s=6.0))  # PX4 drops a transfer after 5 s
    items = mission_items("px4", 30)
    run = upload(memory_link(v), items, "px4")
    assert run.machine.outcome is not None
    assert (run.machine.outcome.result, run.machine.outcome.last_item_sent) == (
        "PROTOCOL_ERROR",
        9,
    )  # the last request heard
    assert "Operation timeout" in v.statustexts and v.store.count(0) == 0  # PX4 kept its old (empty) plan
    assert 6.0 < run.elapsed_s < 7.5


@pytest.mark.parametrize("autopilot", FLAVOURS)
def test_a_vehicle_gone_silent_ends_the_transfer_after_link_silence_timeout(autopilot: str) -> None:
    v = vehicle(autopilot, FaultSpec(silent_after_items=5))
    timing = ProtocolTiming(link_silence_timeout_s=3.0)
    run = upload(memory_link(v), mission_items(autopilot, 20), autopilot, RetryTimer(timing))
    assert run.machine.outcome is not None
    assert (run.machine.outcome.result, run.machine.outcome.last_item_sent) == ("TIMEOUT", 5)
    assert 3.0 <= run.elapsed_s < 4.1 and "no progress" in run.machine.outcome.note


NACKS = [  # (MAV_MISSION_RESULT on item 5, the reason reported; both autopilots)
    (m.MAV_MISSION_ERROR, "PROTOCOL_ERROR"),
    (m.MAV_MISSION_UNSUPPORTED_FRAME, "UNSUPPORTED"),
    (m.MAV_MISSION_INVALID_PARAM4, "INVALID_ARGUMENT"),
    (m.MAV_MISSION_DENIED, "DENIED"),
    (m.MAV_MISSION_OPERATION_CANCELLED, "TRANSFER_CANCELLED"),
    (m.MAV_MISSION_INVALID_SEQUENCE, "INVALID_SEQUENCE"),
]


@pytest.mark.parametrize("autopilot", FLAVOURS)
@pytest.mark.parametrize(("code", "reason"), NACKS)
def test_a_nack_ends_the_upload_with_its_reason_and_the_item_the_vehicle_was_asking_for(
    autopilot: str, code: int, reason: str
) -> None:
    v = vehicle(autopilot, FaultSpec(nack_item_seq=5, nack_item_result=code))
    run = upload(memory_link(v), mission_items(autopilot, 20), autopilot)
    assert run.machine.outcome is not None
    assert (run.machine.outcome.result, run.machine.outcome.last_item_sent) == (reason, 5)
    assert run.elapsed_s < 0.5  # believed after one more try, not after the silence timeout


def test_a_count_beyond_capacity_is_refused_before_any_item() -> None:
    v = vehicle("ardupilot", mission_capacity=10)
    run = upload(memory_link(v), mission_items("ardupilot", 20), "ardupilot")
    assert run.machine.outcome is not None
    assert (run.machine.outcome.result, run.machine.outcome.last_item_sent) == ("TOO_MANY_MISSION_ITEMS", None)
    assert run.count("MISSION_ITEM_INT") == 0


def test_lost_final_ack_px4_acknowledges_the_repeat_ardupilot_leaves_it_unconfirmed() -> None:
    px4, ardu = vehicle("px4", FaultSpec(drop_final_acks=1)), vehicle("ardupilot", FaultSpec(drop_final_acks=1))
    px4_items, ardu_items = mission_items("px4", 10), mission_items("ardupilot", 10)
    px4_run = upload(memory_link(px4), px4_items, "px4")
    ardu_run = upload(memory_link(ardu), ardu_items, "ardupilot")
    assert px4_run.machine.outcome is not None and px4_run.machine.outcome.ok
    assert ardu_run.machine.outcome is not None and ardu_run.machine.outcome.result == "UNCONFIRMED"
    assert holds(px4, px4_items, "px4") and holds(ardu, ardu_items, "ardupilot")


@pytest.mark.parametrize("autopilot", FLAVOURS)
@pytest.mark.parametrize("seed", [5, 6, 7])
def test_duplicated_and_reordered_datagrams_do_not_trip_the_upload(autopilot: str, seed: int) -> None:
    """A GCS taking ArduPilot's INVALID_SEQUENCE (or a late NACK) at its word fails here; this one does not."""
    faults = FaultSpec(seed=seed, duplicate_prob=0.2, reorder_prob=0.2, reorder_delay_s=0.02, **LOSS10)
    v = vehicle(autopilot, faults)
    items = mission_items(autopilot, 40)
    run = upload(memory_link(v), items, autopilot)
    assert run.machine.outcome is not None and run.machine.outcome.result in ("SUCCESS", "UNCONFIRMED")
    assert holds(v, items, autopilot)


def test_ardupilot_restarting_on_a_repeated_count_is_followed_from_item_0() -> None:
    v = vehicle("ardupilot")
    link = memory_link(v)
    items = mission_items("ardupilot", 30)
    run = Run(link, UploadMachine(items, 0, "ardupilot", RetryTimer(ProtocolTiming())))
    run.send(run.machine.start(link.now_s))
    run.resume(0.02)  # a few items in
    assert run.machine.outcome is None and run.machine.highest > 3
    run.send([Msg("MISSION_COUNT", {"count": len(items), "mission_type": 0})])  # a late copy of the COUNT
    run.resume(5.0)
    assert run.machine.outcome is not None and run.machine.outcome.ok and holds(v, items, "ardupilot")


@pytest.mark.parametrize("autopilot", FLAVOURS)
def test_stale_acks_neither_finish_nor_break_a_transfer(autopilot: str) -> None:
    v = vehicle(autopilot)
    link = memory_link(v)
    items = mission_items(autopilot, 30)
    machine = UploadMachine(items, 0, autopilot, RetryTimer(ProtocolTiming()))
    run = Run(link, machine)
    run.send(machine.start(link.now_s))
    run.resume(0.02)
    for result in (m.MAV_MISSION_ACCEPTED, m.MAV_MISSION_ERROR):  # left over from an earlier transfer
        run.send(machine.on_message(Msg("MISSION_ACK", {"type": result, "mission_type": 0}), link.now_s))
        assert machine.outcome is None
    run.resume(5.0)
    assert machine.outcome is not None and machine.outcome.ok and holds(v, items, autopilot)
    down = Run(link, DownloadMachine(0, autopilot, machine.timer))
    down.send(down.machine.start(link.now_s))
    down.resume(0.01)
    down.send(down.machine.on_message(Msg("MISSION_ACK", {"type": m.MAV_MISSION_INVALID_SEQUENCE}), link.now_s))
    assert down.resume(5.0).ok


def test_ardupilot_downloads_keep_a_window_of_requests_px4_one_at_a_time() -> None:
    for autopilot, window in (("ardupilot", 8), ("px4", 1)):
        v = vehicle(autopilot)
        link = memory_link(v)
        assert upload(link, mission_items(autopilot, 40), autopilot).machine.outcome is not None
        run = download(link, autopilot)
        assert run.machine.outcome is not None and run.machine.outcome.ok
        requests = [t for t, msg in run.sent if msg.name == "MISSION_REQUEST_INT"]
        assert sum(1 for t in requests if t == requests[0]) == window
        assert "WPM: REJ. CMD: Req. WP was unexpected" not in v.statustexts


def test_ardupilot_refuses_a_download_while_another_gcs_uploads() -> None:
    v = vehicle("ardupilot")
    other = MemoryLink(v, system_id=246, step_s=0.002)
    other.send(m.MAVLink_mission_count_message(1, 1, 5, 0))
    other.run(0.01)
    run = download(memory_link(v), "ardupilot")
    assert run.machine.outcome is not None and run.machine.outcome.result == "DENIED"


@pytest.mark.parametrize("autopilot", FLAVOURS)
def test_fence_upload_download_and_clear_over_30_percent_loss(autopilot: str) -> None:
    faults = FaultSpec(seed=3, loss_to_vehicle=0.3, loss_from_vehicle=0.3)
    v = vehicle(autopilot, faults)
    link, timer = memory_link(v), RetryTimer(ProtocolTiming())
    fence = fence_items()
    assert upload(link, fence, autopilot, timer, mission_type=1).machine.outcome is not None
    assert holds(v, fence, autopilot, 1)
    down = download(link, autopilot, timer, mission_type=1)
    assert down.machine.outcome is not None and down.machine.outcome.ok
    clear = Run(link, ClearMachine(1, timer))
    assert clear.go().ok and v.store.count(1) == 0


def test_retry_timer_follows_the_round_trip_within_its_bounds_and_backs_off() -> None:
    timing = ProtocolTiming(item_timeout_min_s=0.05, item_timeout_max_s=1.0)
    timer = RetryTimer(timing)
    assert timer.timeout_s == 0.25  # nothing measured yet
    for _ in range(20):
        timer.sample(0.002)
    assert timer.timeout_s == 0.05  # 2 ms round trips: the floor
    for _ in range(40):
        timer.sample(0.2)
    assert 0.2 < timer.timeout_s < 0.3  # a slow radio link: the estimate follows it
    base = timer.timeout_s
    timer.expired()
    assert timer.timeout_s == pytest.approx(1.5 * base)
    for _ in range(20):
        timer.expired()
    assert timer.timeout_s == 1.0
    timer.progressed()
    assert timer.timeout_s == base


def test_items_cross_the_json_wire_with_nan_as_null() -> None:
    item = replace(mission_items("px4", 1)[2], param4=math.nan, z=30.25)
    fields = item_fields(item)
    assert fields["param4"] is None and fields["z"] == 30.25 and fields["seq"] == item.seq
    back = item_from_fields({**fields, "target_system": 245, "target_component": 190})
    assert math.isnan(back.param4) and compare_plan([item], [back], "px4", 0) is None
