"""The direct mission-protocol client end to end: real MAVSDK (MavlinkDirect), real UDP, mock autopilots."""

from __future__ import annotations

import time
from dataclasses import replace

import pytest

from gcs.uplink.fleet import Fleet
from gcs.uplink.results import Stage, format_results
from sitl_mocks.dialect import mavlink as m
from sitl_mocks.spec import FaultSpec
from tests.gcs.uplink_support import FAST, MockCraft, holds, mock_fleet, plan, run

LOSS10 = {"loss_to_vehicle": 0.1, "loss_from_vehicle": 0.1}


def test_px4_and_ardupilot_complete_a_100_item_upload_and_verify_at_10_percent_loss_both_ways() -> None:
    crafts = [
        MockCraft("px4", 1, "px4", FaultSpec(seed=21, **LOSS10)),
        MockCraft("ardu", 2, "ardupilot", FaultSpec(seed=22, **LOSS10)),
    ]
    missions = {c.uav_id: plan(c.uav_id, c.autopilot, n_waypoints=97 if c.autopilot == "px4" else 96) for c in crafts}
    assert {len(p.mission) for p in missions.values()} == {100}
    with mock_fleet(crafts) as (runner, vehicles):

        async def go() -> dict:
            async with Fleet(vehicles, FAST) as fleet:
                return await fleet.upload(missions)

        started = time.monotonic()
        results = run(go())
        elapsed = time.monotonic() - started
        for c in crafts:
            r = results[c.uav_id]
            assert r.ok, format_results(results)
            assert r.verified == {"mission": 100, "fence": 4, "rally": 2}
            assert r.attempts <= 7  # 3 uploads + 3 verifications (+ 1 download proving an unconfirmed upload)
            assert holds(runner, c.system_id, c.autopilot, missions[c.uav_id])
    assert elapsed < 15.0


def test_a_fade_longer_than_mavsdks_2_5_s_is_ridden_out_without_restarting() -> None:
    fade = FaultSpec(blackout_after_items=15, blackout_s=3.5)
    crafts = [MockCraft("px4", 1, "px4", fade), MockCraft("ardu", 2, "ardupilot", fade)]
    missions = {c.uav_id: plan(c.uav_id, c.autopilot, n_waypoints=30, fence=0, rally=0) for c in crafts}
    options = replace(FAST, replace_empty=False)
    with mock_fleet(crafts) as (runner, vehicles):

        async def go() -> dict:
            async with Fleet(vehicles, options) as fleet:
                return await fleet.upload(missions)

        results = run(go())
        for c in crafts:
            r = results[c.uav_id]
            assert r.ok and r.attempts == 2, str(r)  # one upload (no restart from item 0), one verification
            assert r.elapsed_s > 3.5
            assert holds(runner, c.system_id, c.autopilot, missions[c.uav_id])


def test_a_fence_nack_names_the_stage_and_item_and_the_other_vehicle_is_unaffected() -> None:
    nack = FaultSpec(nack_item_seq=2, nack_item_result=m.MAV_MISSION_INVALID_PARAM1, nack_mission_type=1)
    crafts = [MockCraft("bad", 1, "ardupilot", nack), MockCraft("good", 2, "px4", FaultSpec(seed=4, **LOSS10))]
    missions = {c.uav_id: plan(c.uav_id, c.autopilot) for c in crafts}
    with mock_fleet(crafts) as (_, vehicles):
        results = run(_upload(vehicles, missions, FAST))
    bad = results["bad"]
    assert (bad.ok, bad.stage, bad.reason, bad.item_seq) == (False, Stage.UPLOAD_FENCE, "INVALID_ARGUMENT", 2)
    assert bad.attempts == 2 and "bad" in str(bad)  # the mission, then the fence once: permanent, not retried
    assert results["good"].ok, format_results(results)


@pytest.mark.parametrize("transfer", ["direct", "mavsdk"])
def test_both_transfer_implementations_put_the_same_plan_on_both_autopilots(transfer: str) -> None:
    crafts = [MockCraft("px4", 1, "px4"), MockCraft("ardu", 2, "ardupilot")]
    missions = {c.uav_id: plan(c.uav_id, c.autopilot, n_waypoints=8) for c in crafts}
    with mock_fleet(crafts) as (runner, vehicles):
        results = run(_upload(vehicles, missions, replace(FAST, transfer=transfer)))
        assert all(r.ok for r in results.values()), format_results(results)
        for c in crafts:
            assert holds(runner, c.system_id, c.autopilot, missions[c.uav_id])


async def _upload(vehicles: list, missions: dict, options: object) -> dict:
    async with Fleet(vehicles, options) as fleet:  # type: ignore[arg-type]
        return await fleet.upload(missions)
