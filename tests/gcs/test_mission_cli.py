"""``sar-gcs mission`` and ``sar-gcs upload`` on planner output directories (plan.geojson + terrain.tif)."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest

from gcs import cli
from gcs.commands import upload as upload_cmd
from gcs.config.load import load_config
from gcs.errors import ConfigError, SortieError
from gcs.geo.dem import read_dem_native, write_terrain_geotiff
from gcs.geo.geodetic import LocalFrame
from gcs.outputs.plan_geojson import read_plan
from gcs.uplink.results import Stage, VehicleResult
from planner.grid import GridSpec
from planner.scenario import NoFlyZone
from planner.terrain import Terrain
from sitl_mocks.runner import MockRunner
from sitl_mocks.spec import UdpLinkSpec, VehicleSpec
from tests.gcs import mission_helpers as mh
from tests.gcs.uplink_support import free_udp_port

FLEET = """
[[fleet]]
uav_id = "uav1"
connection_url = "udpin://0.0.0.0:14540"
system_id = 1
autopilot = "px4"

[[fleet]]
uav_id = "uav2"
connection_url = "udpin://0.0.0.0:14540"
system_id = 2
autopilot = "ardupilot"

[mission]
rtl_alt_rel_home_m = 150.0
camera_trigger_distance_m = 20.0
"""
UPLINK_FAST = "[uplink]\ndiscovery_timeout_s = 0.5\nretry_delay_s = 0.1\nreconnect_timeout_s = 1.0\n"


@pytest.fixture(scope="module")
def plan_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    terrain = mh.terrain(11, relief_m=60.0)
    scen = mh.scenario(terrain, (NoFlyZone("mast", np.array([150.0, 1050.0]), 40.0),))
    rng = np.random.default_rng(11)
    paths = [mh.curvy_path(rng, 1200.0, uav_id=u, n=20) for u in ("uav1", "uav2", "uav3")]
    return mh.write_plan_dir(tmp_path_factory.mktemp("plan"), scen, paths).parent


@pytest.fixture
def config(tmp_path: Path) -> Path:
    path = tmp_path / "fleet.toml"
    path.write_text(FLEET)
    return path


def test_mission_writes_plans_kml_and_summary(plan_dir: Path, config: Path, tmp_path: Path, capsys):
    out = tmp_path / "out"
    rc = cli.main(["mission", "--plan", str(plan_dir / "plan.geojson"), "--config", str(config), "--out", str(out)])
    assert rc == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "mission_summary.json", "plan.kml", "uav1.plan", "uav2.plan", "uav3.plan"]  # fmt: skip
    firmware = {
        u: json.loads((out / f"{u}.plan").read_text())["mission"]["firmwareType"] for u in ("uav1", "uav2", "uav3")
    }
    assert firmware == {"uav1": 12, "uav2": 3, "uav3": 12}  # uav3 is not in [[fleet]]: --autopilot default px4
    summary = json.loads((out / "mission_summary.json").read_text())
    assert summary["verified_by_mavsdk_import"] is True
    for v in summary["vehicles"]:
        assert v["items_per_km"] == pytest.approx(v["mission_items"] / (v["path_length_m"] / 1000), rel=1e-3)
        assert v["min_clearance_m"] >= 10.0 and v["max_lateral_error_m"] <= 2.0 and v["fence_items"] == 5
    assert summary["min_clearance_m"] == min(v["min_clearance_m"] for v in summary["vehicles"])
    sortie = {v["uav_id"]: v for v in summary["vehicles"]}
    for uav_id in ("uav1", "uav2"):  # [[fleet]] vehicles: [fleet_defaults] endurance_s, the [uav] reserve
        v = sortie[uav_id]
        assert (v["endurance_s"], v["reserve_s"], v["wind_m_s"], v["wind_from_deg"]) == (1200.0, 240.0, 0.0, 0.0)
        # at least the path at the cruise airspeed (8 m/s), plus the climb and descent over launch and recovery
        assert v["path_length_m"] / 8.0 < v["sortie_time_s"] < v["endurance_s"] - v["reserve_s"]
    assert (sortie["uav3"]["endurance_s"], sortie["uav3"]["reserve_s"]) == (None, None)  # no endurance configured
    printed = capsys.readouterr().out
    assert "items/km" in printed and "uav2       ardupilot" in printed and "sortie s" in printed


def _copy_plan(plan_dir: Path, tmp_path: Path, edit=None, terrain: Terrain | None = None) -> Path:
    doc = json.loads((plan_dir / "plan.geojson").read_text())
    if edit is not None:
        edit(doc)
    target = tmp_path / "p"
    target.mkdir()
    (target / "plan.geojson").write_text(json.dumps(doc))
    frame = LocalFrame(mh.ORIGIN)
    t = terrain or read_dem_native(plan_dir / "terrain.tif", frame, "synthetic")
    write_terrain_geotiff(target / "terrain.tif", t, frame)
    return target / "plan.geojson"


def _run_mission(plan: Path, tmp_path: Path, *extra: str) -> int:
    return cli.main(["mission", "--plan", str(plan), "--out", str(tmp_path / "out"), *extra])


def _uav2(doc) -> dict:
    return next(f for f in doc["features"] if f["properties"].get("uav_id") == "uav2")


def test_nan_coordinates_are_an_error_naming_the_vehicle(plan_dir: Path, tmp_path: Path, capsys):
    plan = _copy_plan(plan_dir, tmp_path, lambda d: _uav2(d)["geometry"]["coordinates"][4].__setitem__(1, float("nan")))
    assert _run_mission(plan, tmp_path) == 2
    err = capsys.readouterr().err
    assert "'uav2'" in err and "NaN" in err
    assert not (tmp_path / "out").exists()


def test_path_outside_the_dem_is_an_error_naming_the_vehicle(plan_dir: Path, tmp_path: Path, capsys):
    frame = LocalFrame(mh.ORIGIN)
    full = read_dem_native(plan_dir / "terrain.tif", frame, "synthetic")
    small = Terrain(GridSpec(0.0, 0.0, 10.0, 60, 120), full.elevation_amsl_m[:, :60], "synthetic")  # west half
    assert _run_mission(_copy_plan(plan_dir, tmp_path, terrain=small), tmp_path) == 2
    err = capsys.readouterr().err
    assert "uav 'uav1'" in err and "leaves the DEM" in err


def test_a_different_dem_is_detected(plan_dir: Path, tmp_path: Path, capsys):
    other = mh.terrain(12, relief_m=60.0)
    assert _run_mission(_copy_plan(plan_dir, tmp_path, terrain=other), tmp_path) == 2
    assert "disagrees with terrain.tif" in capsys.readouterr().err


def test_missing_terrain_tif_is_an_error(plan_dir: Path, tmp_path: Path, capsys):
    plan = _copy_plan(plan_dir, tmp_path)
    (plan.parent / "terrain.tif").unlink()
    assert _run_mission(plan, tmp_path) == 2
    assert "no terrain.tif beside" in capsys.readouterr().err


def test_unknown_autopilot_flavour_is_an_error_naming_the_vehicle(plan_dir: Path, tmp_path: Path, capsys):
    assert _run_mission(plan_dir / "plan.geojson", tmp_path, "--autopilot", "inav") == 2
    assert "uav 'uav1': unknown autopilot flavour 'inav'" in capsys.readouterr().err


def test_ellipsoidal_dem_without_geoid_grid_is_refused(plan_dir: Path, tmp_path: Path, capsys):
    plan = _copy_plan(plan_dir, tmp_path, lambda d: d["properties"].__setitem__("vertical_datum", "WGS84_ELLIPSOID"))
    cfg = tmp_path / "egm.toml"
    cfg.write_text('[mission]\nvehicle_vertical_datum = "EGM96"\n')
    assert _run_mission(plan, tmp_path, "--config", str(cfg)) == 2
    assert "geoid grid is missing" in capsys.readouterr().err


def test_upload_dry_run_converts_the_fleet_only(plan_dir: Path, config: Path, capsys):
    rc = cli.main(["upload", "--plan", str(plan_dir / "plan.geojson"), "--config", str(config), "--dry-run"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "uav3: in the plan but not in [[fleet]]; not uploaded" in out
    assert "dry run: 2 missions converted and checked; nothing uploaded" in out


def test_upload_to_vehicles_that_do_not_answer_fails_by_name_within_the_configured_discovery_timeout(
    plan_dir: Path, tmp_path: Path, capsys
):
    port = free_udp_port()
    cfg = tmp_path / "silent.toml"
    cfg.write_text(FLEET.replace("udpin://0.0.0.0:14540", f"udpin://127.0.0.1:{port}") + UPLINK_FAST)
    started = time.monotonic()
    assert cli.main(["upload", "--plan", str(plan_dir / "plan.geojson"), "--config", str(cfg)]) == 1
    assert time.monotonic() - started < 5.0  # [uplink] discovery_timeout_s = 0.5 was used, not the default 10 s
    out = capsys.readouterr().out
    for uav_id, sysid in (("uav1", 1), ("uav2", 2)):
        line = next(x for x in out.splitlines() if x.startswith(uav_id) and "sysid" in x)
        assert "FAILED in discover: NOT_DISCOVERED" in line and f"system id {sysid}" in line


@pytest.mark.parametrize("failed, rc", [(set(), 0), ({"uav2"}, 1)])
def test_upload_hands_each_fleet_vehicle_its_mission_and_reports_results(plan_dir, config, capsys, failed, rc):
    calls = []

    def fake_upload(vehicles, missions):
        calls.append((vehicles, missions))
        return {v.uav_id: VehicleResult(v.uav_id, v.uav_id not in failed, Stage.DONE) for v in vehicles}

    args = cli.build_parser().parse_args(["upload", "--plan", str(plan_dir / "plan.geojson"), "--config", str(config)])
    assert upload_cmd.run(args, uploader=fake_upload) == rc
    ((vehicles, missions),) = calls
    assert [v.autopilot for v in vehicles] == ["px4", "ardupilot"]
    assert set(missions) == {"uav1", "uav2"}
    assert missions["uav2"].mission[0].command == 16 and missions["uav1"].mission[0].command == 22
    out = capsys.readouterr().out
    assert ("FAILED" in out) == bool(failed)


def test_upload_fleet_vehicle_missing_from_the_plan(plan_dir: Path, tmp_path: Path, capsys):
    cfg = tmp_path / "f.toml"
    cfg.write_text(FLEET.replace('uav_id = "uav2"', 'uav_id = "uav9"'))
    assert cli.main(["upload", "--plan", str(plan_dir / "plan.geojson"), "--config", str(cfg), "--dry-run"]) == 2
    assert "uav 'uav9': the plan has no uav_path for this fleet vehicle" in capsys.readouterr().err


def test_mission_config_section(tmp_path: Path):
    cfg = tmp_path / "m.toml"
    cfg.write_text(
        '[mission]\nalt_frame = "rel_home"\nrally_points_lat_lon_deg = [[47.38, 8.55]]\n[uav]\nalt_max_agl_m = 100.0\n'
    )
    mission = load_config(cfg).mission
    assert (mission.alt_frame, mission.rally_points_lat_lon_deg, mission.max_alt_agl_m) == (
        "rel_home",
        ((47.38, 8.55),),
        100.0,
    )
    bad = [
        ('alt_frame = "agl"', "mission.alt_frame"),
        ("rally_points_lat_lon_deg = [47.0]", "mission.rally_points"),
        ("lateral_tolerance_m = -1.0", "mission.lateral_tolerance_m"),
        ("tolerance_m = 1.0", "mission.tolerance_m"),
    ]
    for text, key in bad:
        cfg.write_text(f"[mission]\n{text}\n")
        with pytest.raises(ConfigError, match=key):
            load_config(cfg)


def test_upload_puts_each_mission_on_its_mock_vehicle_with_the_configs_uplink_options(plan_dir, tmp_path, capsys):
    port = free_udp_port()
    home = {"home_lat_deg": mh.ORIGIN.lat_deg + 0.005, "home_lon_deg": mh.ORIGIN.lon_deg + 0.005}
    specs = [
        (VehicleSpec(sysid, flavour, heartbeat_interval_s=0.25, **home), UdpLinkSpec(gcs_port=port))
        for sysid, flavour in ((1, "px4"), (2, "ardupilot"))
    ]
    cfg = tmp_path / "mocks.toml"
    no_verify = "verify = false\nreplace_empty = false\n"
    cfg.write_text(FLEET.replace("udpin://0.0.0.0:14540", f"udpin://127.0.0.1:{port}") + UPLINK_FAST + no_verify)
    with MockRunner(specs) as runner:
        assert cli.main(["upload", "--plan", str(plan_dir / "plan.geojson"), "--config", str(cfg)]) == 0
        held = {sysid: runner.inspect(sysid, lambda v: v.store.count(0)) for sysid in (1, 2)}
    out = capsys.readouterr().out
    rows = {x.split()[0]: x for x in out.splitlines() if "sysid" in x}
    assert "ok" in rows["uav1"] and "ok" in rows["uav2"]
    assert "verified" not in rows["uav1"] + rows["uav2"]  # [uplink] verify = false reached the uploader
    assert held[1] > 5 and held[2] > 5  # ArduPilot's count includes its home


def _bearing_deg(record) -> float:
    """Bearing from a path's start to its end (degrees clockwise from north)."""
    frame = LocalFrame(mh.ORIGIN)
    xy = frame.to_enu_m(record.lon_deg[[0, -1]], record.lat_deg[[0, -1]])
    east, north = xy[1] - xy[0]
    return float(np.degrees(np.arctan2(east, north)) % 360.0)


def test_a_sortie_that_outlasts_the_fleet_endurance_in_the_wind_is_refused_and_nothing_is_written_or_uploaded(
    plan_dir: Path, config: Path, tmp_path: Path, capsys
):
    plan = plan_dir / "plan.geojson"
    calm = tmp_path / "calm"
    assert cli.main(["mission", "--plan", str(plan), "--config", str(config), "--out", str(calm), "--no-verify"]) == 0
    uav2 = next(v for v in json.loads((calm / "mission_summary.json").read_text())["vehicles"] if v["uav_id"] == "uav2")
    # uav2's endurance leaves 10 % more than its calm sortie; a 5 m/s wind against its way takes more than that.
    endurance_s = round(uav2["sortie_time_s"] * 1.1 / 0.8)
    against = _bearing_deg(read_plan(plan).uav("uav2"))  # blowing from where it heads: against its way
    fleet = FLEET.replace('autopilot = "ardupilot"', f'autopilot = "ardupilot"\nendurance_s = {endurance_s}.0')
    cfg = tmp_path / "short.toml"
    cfg.write_text(fleet)
    ok = tmp_path / "ok"
    assert cli.main(["mission", "--plan", str(plan), "--config", str(cfg), "--out", str(ok), "--no-verify"]) == 0
    cfg.write_text(fleet + f"\n[scenario]\nwind_speed_m_s = 5.0\nwind_from_deg = {against:.1f}\n")
    out = tmp_path / "refused"
    assert cli.main(["mission", "--plan", str(plan), "--config", str(cfg), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    budget = endurance_s * 0.8
    assert "uav 'uav2': sortie of " in err
    assert f"exceeds the endurance of {endurance_s} s less its 20 % reserve ({budget:.0f} s)" in err
    assert f"in a 5 m/s wind from {against:.1f} deg" in err
    assert not out.exists()  # nothing written, for no vehicle
    calls = []
    args = cli.build_parser().parse_args(["upload", "--plan", str(plan), "--config", str(cfg)])
    with pytest.raises(SortieError, match="uav 'uav2': sortie of"):
        upload_cmd.run(args, uploader=lambda vehicles, missions: calls.append(missions) or {})
    assert calls == []  # nothing uploaded, not even uav1's mission
    assert cli.main(["upload", "--plan", str(plan), "--config", str(cfg)]) == 2
    assert "uav 'uav2': sortie of" in capsys.readouterr().err
