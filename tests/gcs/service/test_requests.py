"""Plan and upload request decoding: selector parameters over payload fields, strict names and ranges."""

from __future__ import annotations

import pytest

from gcs.config.load import DEFAULT_SCENARIO, load_config
from gcs.service.protocol import Code, ServiceError
from gcs.service.requests import parse_plan_ref, parse_plan_request, parse_upload_request

SERVICE = load_config(DEFAULT_SCENARIO).service


def plan(params: dict[str, str], payload: bytes | None = None):  # type: ignore[no-untyped-def]
    return parse_plan_request(params, payload, SERVICE.limits)


def test_defaults_payload_and_selector() -> None:
    p = plan({})
    assert (p.uav_ids, p.budget_m, p.seed, p.time_limit_s, p.method) == (None, None, None, None, "risk")
    p = plan({"uavs": "uav1,uav3", "seed": "7"}, b'{"seed": 1, "budget_m": 1500, "time_limit_s": 5}')
    assert p.uav_ids == ("uav1", "uav3") and p.seed == 7 and p.budget_m == 1500.0 and p.time_limit_s == 5.0
    p = plan({}, b'{"uav_ids": ["uav2"], "request_id": "r1"}')
    assert p.uav_ids == ("uav2",) and p.request_id == "r1"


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
