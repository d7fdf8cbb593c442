"""Plan and upload request decoding: selector parameters over payload fields, strict names and ranges."""

from __future__ import annotations

import pytest

from gcs.config.load import DEFAULT_SCENARIO, load_config
from gcs.planning.types import METHODS, PlanRequest
from gcs.service.protocol import Code, ServiceError
from gcs.service.requests import PlanParams, parse_plan_ref, parse_plan_request, parse_upload_request

SERVICE = load_config(DEFAULT_SCENARIO).service
DEFAULT_SEED = 17  # the daemon's [planner] seed in these tests
DEFAULT_METHOD = "rrt_star"  # ... and its [planner] method (not the shipped one, so that a fixed default would show)


def plan(params: dict[str, str], payload: bytes | None = None) -> PlanParams:
    return parse_plan_request(params, payload, SERVICE.limits, DEFAULT_SEED, DEFAULT_METHOD)


def test_defaults_payload_and_selector() -> None:
    p = plan({})
    assert p.request == PlanRequest(None, None, DEFAULT_SEED, None, DEFAULT_METHOD) and p.request_id is None
    p = plan({"uavs": "uav1,uav3", "seed": "7"}, b'{"seed": 1, "budget_m": 1500, "time_limit_s": 5}')
    assert p.request == PlanRequest(("uav1", "uav3"), 1500.0, 7, 5.0, DEFAULT_METHOD)
    p = plan({}, b'{"uav_ids": ["uav2"], "request_id": "r1", "method": "lawnmower"}')
    assert p.request == PlanRequest(("uav2",), None, DEFAULT_SEED, None, "lawnmower") and p.request_id == "r1"


def test_the_echo_shows_the_query_as_sent() -> None:
    """``properties.request`` of a plan: the decoded query, a seed it did not name as null."""
    assert plan({}, b'{"request_id": "r1"}').as_json() == {
        "uav_ids": None, "budget_m": None, "seed": None, "time_limit_s": None, "method": "rrt_star", "request_id": "r1",
    }  # fmt: skip
    echo = plan({"uavs": "uav1", "seed": "0", "time_limit_s": "5"}).as_json()
    assert list(echo) == ["uav_ids", "budget_m", "seed", "time_limit_s", "method", "request_id"]
    assert (echo["uav_ids"], echo["seed"], echo["time_limit_s"]) == (["uav1"], 0, 5.0)


def test_a_plan_time_is_an_iso_time_echoed_only_when_given() -> None:
    p = plan({"at_utc": "2026-05-01T12:00:00+02:00"})
    assert p.at_us == 1777629600 * 1_000_000 and p.as_json()["at_utc"] == "2026-05-01T10:00:00Z"
    assert plan({}).at_us is None and "at_utc" not in plan({}).as_json()
    for bad in ("noon", "2026-05-01T12:00:00"):
        with pytest.raises(ServiceError) as info:
            plan({"at_utc": bad})
        assert (info.value.code, info.value.field) == (Code.INVALID_REQUEST, "at_utc")


def test_the_planners_own_validation_is_an_invalid_request() -> None:
    with pytest.raises(ServiceError) as info:
        plan({"method": "magic"})
    assert (info.value.code, info.value.field) == (Code.INVALID_REQUEST, "method")
    assert info.value.message == f"must be one of {list(METHODS)}, got 'magic'"


@pytest.mark.parametrize(
    ("params", "payload", "field"),
    [
        ({"sed": "1"}, None, "sed"),
        ({"seed": "-1"}, None, "seed"),
        ({"seed": "one"}, None, "seed"),
        ({"time_limit_s": "0"}, None, "time_limit_s"),
        ({"time_limit_s": "601"}, None, "time_limit_s"),
        ({"budget_m": "nan"}, None, "budget_m"),
        ({}, b'{"uav_ids": []}', "uav_ids"),
        ({"uavs": "a,a"}, None, "uav_ids"),
        ({}, b'{"method": ""}', "method"),
        ({"method": "magic"}, None, "method"),
    ],
)
def test_bad_plan_requests_name_the_field(params: dict[str, str], payload: bytes | None, field: str) -> None:
    with pytest.raises(ServiceError) as info:
        plan(params, payload)
    assert info.value.code == Code.INVALID_REQUEST and info.value.field == field


def test_malformed_payload() -> None:
    with pytest.raises(ServiceError) as info:
        plan({}, b"{")
    assert info.value.code == Code.MALFORMED


def test_upload_and_mission_references() -> None:
    assert parse_upload_request({"plan_id": "p1", "uavs": "uav2"}, None).uav_ids == ("uav2",)
    with pytest.raises(ServiceError) as info:
        parse_upload_request({}, None)
    assert info.value.field == "plan_id"
    assert parse_plan_ref({}, None) == "latest" and parse_plan_ref({"plan_id": "p9"}, None) == "p9"
