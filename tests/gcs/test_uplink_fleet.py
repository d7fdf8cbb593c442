"""Fleet uploads through the real MAVSDK over UDP loopback to PX4 and ArduPilot mock autopilots."""

from __future__ import annotations

import asyncio
import time
from dataclasses import replace

import pytest

from gcs.commands.upload import fleet_uploader
from gcs.mission.items import MavFrame, VehicleMission
from gcs.uplink.compare import compare_plan
from gcs.uplink.errors import VehicleConnectError
from gcs.uplink.fleet import Fleet
from gcs.uplink.results import Stage, format_results
from sitl_mocks.dialect import mavlink as m
from sitl_mocks.spec import FaultSpec
from tests.gcs.uplink_support import FAST, MockCraft, holds, mock_fleet, plan, run


def test_px4_and_ardupilot_in_one_fleet_hold_exactly_the_plans_sent() -> None:
    crafts = [MockCraft("uav1", 1, "px4"), MockCraft("uav2", 2, "ardupilot")]
    missions = {c.uav_id: plan(c.uav_id, c.autopilot, n_waypoints=10) for c in crafts}
    progress: list[tuple[str, str, float]] = []
    with mock_fleet(crafts) as (runner, vehicles):

        async def go() -> tuple[dict, dict]:
            async with Fleet(vehicles, FAST) as fleet:
                results = await fleet.upload(missions, lambda *p: progress.append(p))
                return results, {uid: await fleet.download(uid) for uid in missions}

        results, downloaded = run(go())
        for c in crafts:
            assert results[c.uav_id].ok, format_results(results)
            assert results[c.uav_id].verified == {"mission": len(missions[c.uav_id].mission), "fence": 4, "rally": 2}
            assert holds(runner, c.system_id, c.autopilot, missions[c.uav_id])
            for kind, name in ((0, "mission"), (1, "fence"), (2, "rally")):
                sent, got = getattr(missions[c.uav_id], name), getattr(downloaded[c.uav_id], name)
                assert compare_plan(sent, got, c.autopilot, kind) is None
        assert runner.inspect(1, lambda v: v.ignored_for_others) > 0  # it saw uav2's traffic and left it alone
    uav1 = [f for uid, stage, f in progress if uid == "uav1" and stage == "upload mission"]
    assert uav1[0] == 0.0 and uav1[-1] == 1.0 and uav1 == sorted(uav1) and len(uav1) > 5
    assert ("uav1", "done", 1.0) in progress


def test_every_vehicle_completes_under_10_percent_loss_both_ways() -> None:
    loss = {"loss_to_vehicle": 0.1, "loss_from_vehicle": 0.1}
    crafts = [
        MockCraft("px4", 1, "px4", FaultSpec(seed=3, **loss)),
        MockCraft("ardu", 2, "ardupilot", FaultSpec(seed=4, **loss)),
    ]
    missions = {c.uav_id: plan(c.uav_id, c.autopilot, n_waypoints=4, rally=1) for c in crafts}
    options = replace(FAST, upload_attempts=6)
    started = time.monotonic()
    with mock_fleet(crafts) as (runner, vehicles):

        async def go() -> dict:
            async with Fleet(vehicles, options) as fleet:
                return await fleet.upload(missions)

        results = run(go())
        assert all(r.ok for r in results.values()), format_results(results)
        for c in crafts:
            assert holds(runner, c.system_id, c.autopilot, missions[c.uav_id])
    assert time.monotonic() - started < 60.0


def test_heavy_loss_on_a_long_mission_ends_at_the_bound_and_is_never_reported_done() -> None:
    loss = {"loss_to_vehicle": 0.3, "loss_from_vehicle": 0.3}
    crafts = [
        MockCraft("px4", 1, "px4", FaultSpec(seed=8, **loss)),
        MockCraft("ardu", 2, "ardupilot", FaultSpec(seed=9, **loss)),
    ]
    missions = {c.uav_id: plan(c.uav_id, c.autopilot, n_waypoints=400, fence=0, rally=0) for c in crafts}
    options = replace(FAST, replace_empty=False, vehicle_timeout_s=3.0)
    with mock_fleet(crafts) as (runner, vehicles):

        async def go() -> tuple[dict, float]:
            async with Fleet(vehicles, options) as fleet:
                started = time.monotonic()
                results = await fleet.upload(missions)
                return results, time.monotonic() - started

        results, elapsed = run(go())
        for c in crafts:
            r = results[c.uav_id]
            assert (r.ok, r.stage, r.reason) == (False, Stage.UPLOAD_MISSION, "GCS_TIMEOUT"), str(r)
            assert "3 s" in r.detail and r.elapsed_s < 3.5
            held = runner.inspect(c.system_id, lambda v: v.store.count(0))
            assert held < len(missions[c.uav_id].mission)  # it really was not all there
        assert runner.inspect(1, lambda v: v.store.count(0)) == 0  # PX4 keeps its old (empty) plan: atomic
    assert elapsed < 3.5  # vehicle_timeout_s bounds every vehicle, concurrently


NACKS = [  # (MAV_MISSION_RESULT injected on item 2, MissionRawResult MAVSDK reports)
    (m.MAV_MISSION_ERROR, "PROTOCOL_ERROR"),
    (m.MAV_MISSION_UNSUPPORTED_FRAME, "UNSUPPORTED"),
    (m.MAV_MISSION_UNSUPPORTED, "UNSUPPORTED"),
    (m.MAV_MISSION_INVALID_PARAM1, "INVALID_ARGUMENT"),
    (m.MAV_MISSION_INVALID_PARAM7, "INVALID_ARGUMENT"),
    (m.MAV_MISSION_DENIED, "DENIED"),
    (m.MAV_MISSION_OPERATION_CANCELLED, "TRANSFER_CANCELLED"),
    (m.MAV_MISSION_INVALID_SEQUENCE, "INVALID_SEQUENCE"),
]


def test_each_nack_surfaces_as_that_vehicles_error_while_the_others_succeed() -> None:
    crafts = [MockCraft("clean_px4", 1, "px4"), MockCraft("clean_ardu", 2, "ardupilot")]
    for i, (code, _) in enumerate(NACKS):
        flavour = "px4" if i % 2 == 0 else "ardupilot"
        crafts.append(MockCraft(f"nack{code}", 10 + i, flavour, FaultSpec(nack_item_seq=2, nack_item_result=code)))
    crafts.append(MockCraft("count_nack", 30, "px4", FaultSpec(nack_count_result=m.MAV_MISSION_NO_SPACE)))
    missions = {c.uav_id: plan(c.uav_id, c.autopilot, fence=0, rally=0) for c in crafts}
    with mock_fleet(crafts) as (_, vehicles):

        async def go() -> dict:
            async with Fleet(vehicles, FAST) as fleet:
                return await fleet.upload(missions)

        results = run(go())
    assert results["clean_px4"].ok and results["clean_ardu"].ok, format_results(results)
    for code, reason in NACKS:
        r = results[f"nack{code}"]
        assert (r.ok, r.stage, r.reason, r.item_seq) == (False, Stage.UPLOAD_MISSION, reason, 2), str(r)
        assert f"nack{code}" in str(r) and reason in str(r)
    count = results["count_nack"]
    assert (count.reason, count.item_seq, count.attempts) == ("TOO_MANY_MISSION_ITEMS", None, 1)


def test_a_mission_beyond_the_vehicles_capacity_is_too_many_items_at_once() -> None:
    crafts = [MockCraft("small", 1, "px4", mission_capacity=8), MockCraft("ardu", 2, "ardupilot", mission_capacity=8)]
    missions = {c.uav_id: plan(c.uav_id, c.autopilot, n_waypoints=6, fence=0, rally=0) for c in crafts}
    assert [len(p.mission) for p in missions.values()] == [9, 10]
    with mock_fleet(crafts) as (runner, vehicles):
        results = fleet_uploader(FAST)(vehicles, missions)  # the blocking way, as sar-gcs upload
        for c in crafts:
            r = results[c.uav_id]
            assert (r.ok, r.reason, r.attempts) == (False, "TOO_MANY_MISSION_ITEMS", 1), str(r)
            assert runner.inspect(c.system_id, lambda v: v.received["MISSION_ITEM_INT"]) == 0


def test_an_unreachable_vehicle_fails_by_name_and_does_not_hold_up_the_others() -> None:
    crafts = [MockCraft("uav1", 1, "px4"), MockCraft("ghost", 9, "ardupilot", with_mock=False)]
    missions = {c.uav_id: plan(c.uav_id, c.autopilot, fence=0, rally=0) for c in crafts}
    options = replace(FAST, discovery_timeout_s=1.5)
    with mock_fleet(crafts) as (_, vehicles):

        async def go() -> dict:
            async with Fleet(vehicles, options) as fleet:
                assert fleet.discovered == {"uav1"}
                return await fleet.upload(missions)

        started = time.monotonic()
        results = run(go())
        assert time.monotonic() - started < 10.0
    assert results["uav1"].ok
    ghost = results["ghost"]
    assert (ghost.stage, ghost.reason) == (Stage.DISCOVER, "NOT_DISCOVERED")
    assert "ghost" in str(ghost) and "system id 9" in ghost.detail
    with pytest.raises(VehicleConnectError, match="ghost"):
        ghost.raise_for_failure()


def test_vehicle_reporting_another_autopilot_gets_nothing() -> None:
    crafts = [MockCraft("uav1", 1, "px4", mock_flavour="ardupilot")]
    with mock_fleet(crafts) as (runner, vehicles):
        results = fleet_uploader(FAST)(vehicles, {"uav1": plan("uav1", "px4")})
        assert results["uav1"].reason == "AUTOPILOT_MISMATCH" and "ardupilot" in results["uav1"].detail
        assert runner.inspect(1, lambda v: v.received["MISSION_COUNT"]) == 0


def test_px4_refuses_terrain_frames_and_ardupilot_nan_in_param1_item_named() -> None:
    crafts = [MockCraft("px4", 1, "px4"), MockCraft("ardu", 2, "ardupilot")]
    px4, ardu = plan("px4", "px4", fence=0, rally=0), plan("ardu", "ardupilot", fence=0, rally=0)
    px4_items = list(px4.mission)
    px4_items[3] = replace(px4_items[3], frame=MavFrame.GLOBAL_TERRAIN_ALT_INT)
    ardu_items = list(ardu.mission)
    ardu_items[4] = replace(ardu_items[4], param1=float("nan"))
    missions = {"px4": VehicleMission("px4", tuple(px4_items)), "ardu": VehicleMission("ardu", tuple(ardu_items))}
    with mock_fleet(crafts) as (_, vehicles):
        results = fleet_uploader(FAST)(vehicles, missions)
    assert (results["px4"].reason, results["px4"].item_seq, results["px4"].attempts) == ("UNSUPPORTED", 3, 1)
    assert (results["ardu"].reason, results["ardu"].item_seq) == ("INVALID_ARGUMENT", 4)


def test_vehicle_going_silent_mid_upload_is_reported_disconnected() -> None:
    crafts = [MockCraft("mute", 1, "px4", FaultSpec(silent_after_items=3)), MockCraft("ok", 2, "ardupilot")]
    missions = {c.uav_id: plan(c.uav_id, c.autopilot, fence=0, rally=0) for c in crafts}
    with mock_fleet(crafts) as (_, vehicles):
        started = time.monotonic()
        results = fleet_uploader(FAST)(vehicles, missions)
        elapsed = time.monotonic() - started
    assert results["ok"].ok
    assert (results["mute"].ok, results["mute"].reason) == (False, "DISCONNECTED"), str(results["mute"])
    assert elapsed < 20.0


def test_lost_final_ack_px4_acks_the_repeat_ardupilot_is_proven_by_download_never_assumed() -> None:
    crafts = [
        MockCraft("px4", 1, "px4", FaultSpec(drop_final_acks=1)),
        MockCraft("a", 2, "ardupilot", FaultSpec(drop_final_acks=1)),
        MockCraft("b", 3, "ardupilot", FaultSpec(drop_final_acks=1)),
    ]
    missions = {c.uav_id: plan(c.uav_id, c.autopilot, fence=0, rally=0) for c in crafts}
    with mock_fleet(crafts) as (runner, vehicles):

        async def go() -> tuple:
            once = replace(FAST, upload_attempts=1, replace_empty=False)  # a retry would succeed: one ACK is dropped
            async with Fleet(vehicles, once) as fleet:
                verified = await fleet.upload({"px4": missions["px4"], "a": missions["a"]})
                fleet.options = replace(once, verify=False)
                unverified = await fleet.upload({"b": missions["b"]})
                return verified, unverified

        verified, unverified = run(go())
        # PX4 answers the repeated last item with ACCEPTED again (mavlink_mission.cpp, idle state)
        assert verified["px4"].ok and verified["px4"].attempts == 2  # the upload, then the verification
        # ArduPilot answers it with ERROR (no longer receiving): only the download proves the upload
        assert verified["a"].ok and verified["a"].verified["mission"] == len(missions["a"].mission)
        assert verified["a"].attempts == 2  # the unconfirmed upload, then the download that proved (verified) it
        assert holds(runner, 3, "ardupilot", missions["b"])  # the vehicle did take it ...
    assert (unverified["b"].ok, unverified["b"].reason) == (False, "UNCONFIRMED")  # ... but nobody confirmed it


def test_start_flies_the_mission_and_clear_leaves_nothing_to_fly() -> None:
    crafts = [MockCraft("px4", 1, "px4", time_scale=200.0), MockCraft("ardu", 2, "ardupilot", time_scale=200.0)]
    missions = {c.uav_id: plan(c.uav_id, c.autopilot, n_waypoints=3) for c in crafts}
    with mock_fleet(crafts) as (runner, vehicles):

        async def go() -> tuple:
            async with Fleet(vehicles, FAST) as fleet:
                uploaded = await fleet.upload(missions)
                started = await fleet.start()
                for _ in range(100):
                    if all(runner.inspect(c.system_id, lambda v: v.flight.finished) for c in crafts):
                        break
                    await asyncio.sleep(0.05)
                return uploaded, started, await fleet.clear(fence=True, rally=True)

        uploaded, started, cleared = run(go())
        assert all(r.ok for r in (*uploaded.values(), *started.values(), *cleared.values()))
        for c in crafts:
            assert runner.inspect(c.system_id, lambda v: (v.flight.finished, v.flight.last_reached)) == (
                True,
                len(missions[c.uav_id].mission) - 1,
            )
        assert runner.inspect(1, lambda v: [v.store.count(t) for t in (0, 1, 2)]) == [0, 0, 0]
        assert runner.inspect(2, lambda v: [v.store.count(t) for t in (0, 1, 2)]) == [1, 0, 0]  # ArduPilot: home
    assert cleared["ardu"].verified == {"mission": 1, "fence": 0, "rally": 0}


def test_a_plan_without_fence_or_rally_removes_the_ones_left_from_an_earlier_plan() -> None:
    crafts = [MockCraft("px4", 1, "px4"), MockCraft("ardu", 2, "ardupilot")]
    first = {c.uav_id: plan(c.uav_id, c.autopilot, fence=4, rally=2) for c in crafts}
    second = {c.uav_id: plan(c.uav_id, c.autopilot, n_waypoints=3, fence=0, rally=0) for c in crafts}
    with mock_fleet(crafts) as (runner, vehicles):

        async def go() -> tuple:
            async with Fleet(vehicles, FAST) as fleet:
                return await fleet.upload(first), await fleet.upload(second)

        before, after = run(go())
        assert all(r.ok for r in (*before.values(), *after.values())), format_results(after)
        for c in crafts:
            assert after[c.uav_id].verified == {"mission": len(second[c.uav_id].mission), "fence": 0, "rally": 0}
            assert runner.inspect(c.system_id, lambda v: (v.store.count(1), v.store.count(2))) == (0, 0)
            assert holds(runner, c.system_id, c.autopilot, second[c.uav_id])


def test_vehicles_added_later_connect_each_url_once_and_a_second_upload_rediscovers_nothing() -> None:
    near, far = [MockCraft("uav1", 1, "px4"), MockCraft("uav2", 2, "ardupilot")], [MockCraft("uav3", 3, "px4")]
    missions = {c.uav_id: plan(c.uav_id, c.autopilot, n_waypoints=4) for c in (*near, *far)}
    with mock_fleet(near) as (_, near_vehicles), mock_fleet(far) as (_, far_vehicles):

        async def go() -> tuple:
            async with Fleet(near_vehicles[:1], FAST) as fleet:  # opened with uav1 only
                assert await fleet.add(near_vehicles[1:]) == [] and fleet.connections == 1  # uav2: same URL
                first = await fleet.upload_timed(missions, vehicles=far_vehicles)  # uav3 joins: a new URL
                counts = (fleet.sdk, fleet.discoveries, fleet.connections)
                second = await fleet.upload_timed(missions, vehicles=[*near_vehicles, *far_vehicles])
                return first, second, counts, (fleet.sdk, fleet.discoveries, fleet.connections)

        (first, first_t), (second, second_t), before, after = run(go())
    assert all(r.ok for r in (*first.values(), *second.values())), format_results(second)
    assert first_t.connect_s > 0.0 and before[1:] == (3, 2)  # three systems discovered, two URLs opened
    assert after[0] is before[0] and after[1:] == before[1:]  # the same MAVSDK instance, nothing new
    assert (second_t.connect_s, second_t.discovery_s) == (0.0, 0.0)
    assert set(second_t.vehicles) == {"uav1", "uav2", "uav3"}
    for t in second_t.vehicles.values():
        assert 0.0 < t.upload_s and 0.0 < t.verify_s and t.upload_s + t.verify_s <= t.total_s <= second_t.total_s


def test_start_without_a_mission_is_refused_at_arming_and_nothing_flies() -> None:
    crafts = [MockCraft("px4", 1, "px4", time_scale=200.0), MockCraft("ardu", 2, "ardupilot", time_scale=200.0)]
    with mock_fleet(crafts) as (runner, vehicles):

        async def go() -> dict:
            async with Fleet(vehicles, FAST) as fleet:
                return await fleet.start()

        started = run(go())
        for c in crafts:
            r = started[c.uav_id]
            assert (r.ok, r.stage) == (False, "arm") and r.reason.startswith("ARM_"), r
            assert r.detail and "arm" in r.detail
            assert runner.inspect(c.system_id, lambda v: v.flight.started) is False
