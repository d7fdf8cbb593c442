"""The [uplink] and [mock_fleet] config tables, and how mock vehicles follow the [[fleet]] entries."""

from __future__ import annotations

from pathlib import Path

import pytest

from gcs.commands.mock_fleet import link_for, mock_specs
from gcs.config.fleet import VehicleConfig
from gcs.config.load import load_config
from gcs.errors import ConfigError
from gcs.uplink.retry import protocol_timing

FLEET = """
[[fleet]]
uav_id = "uav1"
connection_url = "udpin://0.0.0.0:14550"
system_id = 1
autopilot = "px4"
speed_m_s = 11.0

[[fleet]]
uav_id = "uav2"
connection_url = "udpout://127.0.0.1:14560"
system_id = 2
autopilot = "ardupilot"
"""


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "fleet.toml"
    path.write_text(text)
    return path


def test_defaults_are_documented_values_and_mocks_follow_the_fleet(tmp_path: Path) -> None:
    cfg = load_config(_write(tmp_path, FLEET))
    assert (cfg.uplink.upload_attempts, cfg.uplink.verify_attempts, cfg.uplink.verify) == (4, 3, True)
    assert (cfg.uplink.transfer, cfg.uplink.link_silence_timeout_s, cfg.uplink.download_window) == ("direct", 8.0, 8)
    assert cfg.uplink.heartbeat_timeout_s == 3.0
    timing = protocol_timing(cfg.uplink)
    assert (timing.item_timeout_min_s, timing.item_timeout_max_s) == (0.05, 1.0)
    assert [m.uav_id for m in cfg.mock_fleet.vehicles] == ["uav1", "uav2"]
    specs = mock_specs(cfg.fleet, cfg.mock_fleet)
    (px4, px4_link), (ardu, ardu_link) = specs
    assert (px4.system_id, px4.flavour, px4.default_speed_m_s, px4.name) == (1, "px4", 11.0, "uav1")
    assert (px4_link.gcs_host, px4_link.gcs_port, px4_link.bind_port) == ("127.0.0.1", 14550, 0)
    assert (ardu.flavour, ardu_link.bind_port, ardu_link.gcs_port) == ("ardupilot", 14560, 0)
    assert px4.faults.describe() == "none" and px4.time_scale == cfg.mock_fleet.time_scale


def test_overrides_set_one_vehicles_capacity_and_faults(tmp_path: Path) -> None:
    text = (
        FLEET
        + """
[uplink]
upload_attempts = 2
retry_delay_s = 0.5
transfer = "mavsdk"
item_timeout_max_s = 2.0
download_window = 1

[mock_fleet]
time_scale = 3.0
mission_capacity = 700

[[mock_fleet.vehicles]]
uav_id = "uav2"
mission_capacity = 50
loss_to_vehicle = 0.1
nack_item_seq = 3
nack_item_result = 2
deny_second_uploader = true
"""
    )
    cfg = load_config(_write(tmp_path, text))
    assert (cfg.uplink.upload_attempts, cfg.uplink.retry_delay_s) == (2, 0.5)
    assert (cfg.uplink.transfer, cfg.uplink.item_timeout_max_s, cfg.uplink.download_window) == ("mavsdk", 2.0, 1)
    one, two = cfg.mock_fleet.vehicles
    assert (one.mission_capacity, two.mission_capacity, cfg.mock_fleet.time_scale) == (700, 50, 3.0)
    assert (two.faults.loss_to_vehicle, two.faults.nack_item_seq, two.faults.nack_item_result) == (0.1, 3, 2)
    assert two.faults.deny_second_uploader and one.faults.describe() == "none"


@pytest.mark.parametrize(
    ("extra", "key"),
    [
        ('[[mock_fleet.vehicles]]\nuav_id = "uav9"\n', "mock_fleet.vehicles[0].uav_id"),
        ('[[mock_fleet.vehicles]]\nuav_id = "uav1"\nloss_to_vehicle = 1.5\n', "mock_fleet.vehicles[0].loss_to_vehicle"),
        ('[[mock_fleet.vehicles]]\nuav_id = "uav1"\nlos_to_vehicle = 0.1\n', "mock_fleet.vehicles[0].los_to_vehicle"),
        ("[uplink]\nupload_attempts = 0\n", "uplink.upload_attempts"),
        ("[uplink]\nretry_delay_s = -1.0\n", "uplink.retry_delay_s"),
        ('[uplink]\ntransfer = "grpc"\n', "uplink.transfer"),
        ("[uplink]\nitem_timeout_min_s = 0.0\n", "uplink.item_timeout_min_s"),
        ("[uplink]\nitem_timeout_max_s = 0.01\n", "uplink.item_timeout_max_s"),
        ("[uplink]\nlink_silence_timeout_s = 0.0\n", "uplink.link_silence_timeout_s"),
        ("[uplink]\ndownload_window = 0\n", "uplink.download_window"),
        ("[uplink]\nheartbeat_timeout_s = 0.0\n", "uplink.heartbeat_timeout_s"),
        ('[[mock_fleet.vehicles]]\nuav_id = "uav1"\nblackout_s = -1.0\n', "mock_fleet.vehicles[0].blackout_s"),
        ("[mock_fleet]\ntime_scale = 0.0\n", "mock_fleet.time_scale"),
    ],
)
def test_bad_values_name_their_key(tmp_path: Path, extra: str, key: str) -> None:
    with pytest.raises(ConfigError) as err:
        load_config(_write(tmp_path, FLEET + extra))
    assert err.value.key == key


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
    link = link_for(VehicleConfig("uav1", url, 1, "px4"))
    assert ((link.bind_host, link.bind_port), (link.gcs_host, link.gcs_port)) == (bind, gcs)


@pytest.mark.parametrize("url", ["serial:///dev/ttyUSB0:57600", "tcpout://127.0.0.1:5760", "udpin://0.0.0.0"])
def test_urls_a_mock_cannot_serve_are_refused_naming_the_vehicle(url: str) -> None:
    with pytest.raises(ConfigError, match=r"fleet\['uav1'\].connection_url"):
        link_for(VehicleConfig("uav1", url, 1, "px4"))
