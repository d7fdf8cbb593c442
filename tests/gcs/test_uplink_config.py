"""The [uplink] and [mock_fleet] config tables, and how mock vehicles follow the [[fleet]] entries.

The flight configuration keeps ``[mock_fleet]`` as the merged table (unknown keys refused); the mocks parse
it (``sitl_mocks.config``) where mocks run, and ``mock_fleet_for`` reports their errors as ``ConfigError``."""

from __future__ import annotations

from pathlib import Path

import pytest

from gcs.commands.mock_fleet import mock_fleet_for
from gcs.config.load import AppConfig, load_config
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


def _load_with_mocks(path: Path) -> AppConfig:
    cfg = load_config(path)
    mock_fleet_for(cfg.mock_fleet, cfg.fleet)
    return cfg


def test_defaults_are_documented_values_and_mocks_follow_the_fleet(tmp_path: Path) -> None:
    cfg = load_config(_write(tmp_path, FLEET))
    assert (cfg.uplink.upload_attempts, cfg.uplink.verify_attempts, cfg.uplink.verify) == (4, 3, True)
    assert (cfg.uplink.transfer, cfg.uplink.link_silence_timeout_s, cfg.uplink.download_window) == ("direct", 8.0, 8)
    assert cfg.uplink.heartbeat_timeout_s == 3.0
    timing = protocol_timing(cfg.uplink)
    assert (timing.item_timeout_min_s, timing.item_timeout_max_s) == (0.05, 1.0)
    mocks = mock_fleet_for(cfg.mock_fleet, cfg.fleet)
    (px4, px4_link), (ardu, ardu_link) = mocks.vehicles
    assert (px4.system_id, px4.flavour, px4.default_speed_m_s, px4.name) == (1, "px4", 11.0, "uav1")
    assert (px4_link.gcs_host, px4_link.gcs_port, px4_link.bind_port) == ("127.0.0.1", 14550, 0)
    assert (ardu.flavour, ardu_link.bind_port, ardu_link.gcs_port) == ("ardupilot", 14560, 0)
    assert px4.faults.describe() == "none" and px4.time_scale == cfg.mock_fleet["time_scale"] == 10.0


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
    mocks = mock_fleet_for(cfg.mock_fleet, cfg.fleet)
    one, two = mocks.spec("uav1"), mocks.spec("uav2")
    assert (one.mission_capacity, two.mission_capacity, mocks.time_scale, two.time_scale) == (700, 50, 3.0, 3.0)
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
        ("[mock_fleet]\ntime_scal = 1.0\n", "mock_fleet.time_scal"),
        ("[mock_fleet]\nhome_lat_deg = 91.0\n", "mock_fleet.home_lat_deg"),
    ],
)
def test_bad_values_name_their_key(tmp_path: Path, extra: str, key: str) -> None:
    with pytest.raises(ConfigError) as err:
        _load_with_mocks(_write(tmp_path, FLEET + extra))
    assert err.value.key == key


def test_bad_mock_values_do_not_stop_the_flight_config_but_stop_the_mocks(tmp_path: Path) -> None:
    path = _write(tmp_path, FLEET + '[[mock_fleet.vehicles]]\nuav_id = "uav1"\nloss_to_vehicle = 1.5\n')
    cfg = load_config(path)
    assert cfg.mock_fleet["vehicles"] == [{"uav_id": "uav1", "loss_to_vehicle": 1.5}]
    with pytest.raises(ConfigError, match=r"^mock_fleet\.vehicles\[0\]\.loss_to_vehicle: must be a probability"):
        mock_fleet_for(cfg.mock_fleet, cfg.fleet)
