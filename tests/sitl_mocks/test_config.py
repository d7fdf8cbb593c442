"""The mocks' own parse of the ``[mock_fleet]`` table: defaults from ``config/default.toml``, per-vehicle
overrides, and errors that name the dotted key, the value and the unit."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Any

import pytest

from sitl_mocks.config import FleetVehicle, MockConfigError, MockFleet, link_for, parse_mock_fleet
from sitl_mocks.spec import FaultSpec

DEFAULT_TOML = Path(__file__).resolve().parents[2] / "config" / "default.toml"
FLEET = (
    FleetVehicle("uav1", 1, "px4", "udpin://0.0.0.0:14550", 11.0),
    FleetVehicle("uav2", 2, "ardupilot", "udpout://127.0.0.1:14560", 8.0),
)


def table(**top: Any) -> dict[str, Any]:
    """The shipped ``[mock_fleet]`` table with ``top`` keys replaced (``vehicles=[...]`` for overrides)."""
    with DEFAULT_TOML.open("rb") as f:
        data = copy.deepcopy(tomllib.load(f)["mock_fleet"])
    data.update(top)
    return data


def parse(**top: Any) -> MockFleet:
    return parse_mock_fleet(table(**top), FLEET)


def test_each_fleet_vehicle_gets_a_mock_with_its_identity_and_the_shipped_defaults() -> None:
    mocks = parse()
    (px4, px4_link), (ardu, ardu_link) = mocks.vehicles
    defaults = table()
    assert (px4.system_id, px4.flavour, px4.name, px4.default_speed_m_s) == (1, "px4", "uav1", 11.0)
    assert (ardu.system_id, ardu.flavour, ardu.name) == (2, "ardupilot", "uav2")
    assert px4.mission_capacity == defaults["mission_capacity"] and px4.home_lat_deg == defaults["home_lat_deg"]
    assert px4.time_scale == ardu.time_scale == mocks.time_scale == defaults["time_scale"]
    assert px4.faults == ardu.faults == FaultSpec()
    assert (px4_link.gcs_host, px4_link.gcs_port, px4_link.bind_port) == ("127.0.0.1", 14550, 0)
    assert (ardu_link.bind_host, ardu_link.bind_port, ardu_link.gcs_port) == ("127.0.0.1", 14560, 0)


def test_an_override_sets_one_vehicles_capacity_home_and_faults_only() -> None:
    override = {
        "uav_id": "uav2",
        "mission_capacity": 50,
        "home_alt_amsl_m": 1200,
        "loss_to_vehicle": 0.1,
        "latency_s": 0.05,
        "nack_item_seq": 3,
        "deny_second_uploader": True,
    }
    mocks = parse(time_scale=3.0, fence_capacity=10, vehicles=[override])
    one, two = mocks.spec("uav1"), mocks.spec("uav2")
    assert (one.mission_capacity, two.mission_capacity) == (table()["mission_capacity"], 50)
    assert (one.fence_capacity, two.fence_capacity, two.time_scale) == (10, 10, 3.0)
    assert (one.home_alt_amsl_m, two.home_alt_amsl_m) == (table()["home_alt_amsl_m"], 1200.0)
    assert (two.faults.loss_to_vehicle, two.faults.latency_s, two.faults.nack_item_seq) == (0.1, 0.05, 3)
    assert two.faults.deny_second_uploader and one.faults.describe() == "none"


def test_the_parser_reads_the_table_without_changing_it() -> None:
    data = table(vehicles=[{"uav_id": "uav1", "seed": 4}])
    before = copy.deepcopy(data)
    parse_mock_fleet(data, FLEET)
    assert data == before


@pytest.mark.parametrize(
    ("top", "key", "words"),
    [
        ({"time_scale": 0.0}, "mock_fleet.time_scale", "must be > 0 (sim s per wall s), got 0.0"),
        ({"time_scale": "fast"}, "mock_fleet.time_scale", "got 'fast'"),
        ({"mission_capacity": -1}, "mock_fleet.mission_capacity", "must be >= 0, got -1"),
        ({"rally_capacity": 70000}, "mock_fleet.rally_capacity", "must be in 0..65535 items, got 70000"),
        ({"home_lat_deg": 95.0}, "mock_fleet.home_lat_deg", "must be in [-90, 90] deg, got 95.0"),
        ({"home_alt_amsl_m": True}, "mock_fleet.home_alt_amsl_m", "finite number in m, got True"),
        ({"time_scal": 1.0}, "mock_fleet.time_scal", "unknown key"),
        ({"vehicles": {}}, "mock_fleet.vehicles", "must be an array of tables"),
    ],
)
def test_bad_fleet_wide_values_name_key_value_and_unit(top: dict[str, Any], key: str, words: str) -> None:
    with pytest.raises(MockConfigError) as err:
        parse(**top)
    assert err.value.key == key and words in err.value.detail
    assert str(err.value).startswith(f"{key}: ") and isinstance(err.value, ValueError)


@pytest.mark.parametrize(
    ("override", "key", "words"),
    [
        ({"uav_id": "uav9"}, "uav_id", "names no [[fleet]] vehicle: 'uav9'"),
        ({"mission_capacity": 5}, "uav_id", "missing"),
        ({"uav_id": "uav1", "los_to_vehicle": 0.1}, "los_to_vehicle", "unknown key"),
        ({"uav_id": "uav1", "loss_to_vehicle": 1.5}, "loss_to_vehicle", "must be a probability in [0, 1], got 1.5"),
        ({"uav_id": "uav1", "blackout_s": -1.0}, "blackout_s", "must be >= 0 s, got -1.0 s"),
        ({"uav_id": "uav1", "latency_s": "0.1"}, "latency_s", "must be a finite number in s, got '0.1'"),
        ({"uav_id": "uav1", "nack_item_seq": -2}, "nack_item_seq", "must be >= -1, got -2"),
        ({"uav_id": "uav1", "deny_second_uploader": 1}, "deny_second_uploader", "true or false, got 1"),
        ({"uav_id": "uav1", "home_lon_deg": 200}, "home_lon_deg", "must be in [-180, 180] deg, got 200.0"),
    ],
)
def test_bad_override_values_name_the_vehicles_key(override: dict[str, Any], key: str, words: str) -> None:
    good = {"uav_id": "uav2", "seed": 1}
    with pytest.raises(MockConfigError) as err:
        parse(vehicles=[good, override])
    assert err.value.key == f"mock_fleet.vehicles[1].{key}" and words in err.value.detail


def test_a_key_missing_from_the_table_is_named() -> None:
    data = table()
    del data["home_lon_deg"]
    with pytest.raises(MockConfigError, match=r"^mock_fleet\.home_lon_deg: missing$"):
        parse_mock_fleet(data, FLEET)


def test_a_port_two_udpout_mocks_would_share_is_refused() -> None:
    fleet = [FleetVehicle(f"uav{i}", i, "px4", "udpout://127.0.0.1:14600", 8.0) for i in (1, 2)]
    with pytest.raises(MockConfigError) as err:
        parse_mock_fleet(table(), fleet)
    assert err.value.key == "fleet" and "[14600, 14600]" in err.value.detail


@pytest.mark.parametrize(
    ("url", "bind", "gcs"),
    [
        ("udpin://0.0.0.0:14540", ("127.0.0.1", 0), ("127.0.0.1", 14540)),
        ("udpin://192.168.1.5:14540", ("127.0.0.1", 0), ("192.168.1.5", 14540)),
        ("udp://:14540", ("127.0.0.1", 0), ("127.0.0.1", 14540)),
        ("udpout://127.0.0.1:14600", ("127.0.0.1", 14600), ("127.0.0.1", 0)),
    ],
)
def test_the_mock_is_reachable_the_way_the_connection_url_says(url: str, bind: tuple, gcs: tuple) -> None:
    link = link_for(FleetVehicle("uav1", 1, "px4", url, 8.0))
    assert ((link.bind_host, link.bind_port), (link.gcs_host, link.gcs_port)) == (bind, gcs)


@pytest.mark.parametrize("url", ["serial:///dev/ttyUSB0:57600", "tcpout://127.0.0.1:5760", "udpin://0.0.0.0"])
def test_urls_a_mock_cannot_serve_are_refused_naming_the_vehicle(url: str) -> None:
    with pytest.raises(MockConfigError) as err:
        link_for(FleetVehicle("uav1", 1, "px4", url, 8.0))
    assert err.value.key == "fleet['uav1'].connection_url" and repr(url) in err.value.detail


def test_flight_model_keys_have_shipped_defaults_and_per_vehicle_overrides() -> None:
    mocks = parse(endurance_s=600.0, vehicles=[{"uav_id": "uav2", "battery_pct": 40.0, "rtl_alt_m": 50.0}])
    one, two = mocks.spec("uav1"), mocks.spec("uav2")
    assert (one.endurance_s, one.battery_pct, one.rtl_alt_m) == (600.0, 100.0, 30.0)
    assert (two.endurance_s, two.battery_pct, two.rtl_alt_m) == (600.0, 40.0, 50.0)
    assert (one.climb_rate_m_s, one.descent_rate_m_s) == (3.0, 1.5)
    with pytest.raises(MockConfigError, match=r"^mock_fleet\.vehicles\[0\]\.battery_pct: must be in \[0, 100\] %"):
        parse(vehicles=[{"uav_id": "uav1", "battery_pct": 120.0}])
