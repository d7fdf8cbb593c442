"""The configuration loader: defaults, overrides and errors that name the key, value and unit."""

from __future__ import annotations

from pathlib import Path

import pytest

from gcs.config.load import DEFAULT_SCENARIO, load_config
from gcs.errors import ConfigError
from gcs.planning.world import build_scenario

SECTOR = """
[[sectors]]
sector_id = "A"
polygon_enu_m = {polygon}
entry_enu_m = {entry}
exit_enu_m = [190.0, 390.0]
searcher_count = 2
searcher_speed_m_s = 1.4
"""
SQUARE = "[[0.0, 0.0], [200.0, 0.0], [200.0, 400.0], [0.0, 400.0]]"
BOWTIE = "[[0.0, 0.0], [200.0, 400.0], [200.0, 0.0], [0.0, 400.0]]"


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    return path


def test_paper_scenario_loads_with_the_papers_values() -> None:
    cfg = load_config(DEFAULT_SCENARIO).scenario
    d = cfg.lost_person.dynamic
    assert (d.mass_kg, d.friction, d.self_acceleration, d.alpha, d.beta) == (70.0, 1e-3, 1e-5, -5.0, 0.3)
    assert cfg.lost_person.walkers == 25000
    assert (cfg.grid.n_x, cfg.grid.n_y, cfg.grid.resolution_m) == (40, 40, 10.0)
    assert [s.searcher_count for s in cfg.sectors] == [2, 2]
    assert len(cfg.uav_team.uavs) == 3


@pytest.mark.parametrize(
    "text, key, fragment",
    [
        ("[lost_person]\nlkp_enu_m = [900.0, 50.0]\n", "lost_person.lkp_enu_m", "outside the search area"),
        (SECTOR.format(polygon=BOWTIE, entry="[10.0, 10.0]"), "sectors[0].polygon_enu_m", "self-intersecting"),
        (SECTOR.format(polygon=SQUARE, entry="[300.0, 10.0]"), "sectors[0].entry_enu_m", "outside sector"),
        ("[area]\nresolution_m = -10.0\n", "area.resolution_m", "-10.0 m"),
        ('[area]\nresolution_m = "ten"\n', "area.resolution_m", "finite number in m"),
        ("[terain]\nseed = 3\n", "terain", "unknown key"),
        ("[lost_person.dynamic]\ntime_step = 2.0\n", "lost_person.dynamic.time_step", "unknown key"),
        (
            '[lost_person]\nmodel = "ring"\n[lost_person.ring]\ndistance_quantiles_km = []\n',
            "lost_person.ring.distance_quantiles_km",
            "25/50/75/95",
        ),
        ("[searchers]\ngradient_off_slope_deg = 40.0\n", "searchers.gradient_off_slope_deg", "40.0 deg"),
        ("[uav]\nalt_min_agl_m = 200.0\n", "uav.alt_min_agl_m", "200.0 m"),
        ('[planner]\nmethod = "best"\n', "planner.method", "must be one of"),
    ],
)
def test_bad_input_raises_a_clear_error_naming_the_key(tmp_path: Path, text: str, key: str, fragment: str) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError) as err:
        build_scenario(load_config(DEFAULT_SCENARIO, path).scenario)
    assert err.value.key == key
    assert fragment in str(err.value)


def test_arrays_of_tables_replace_the_default_list(tmp_path: Path) -> None:
    path = _write(tmp_path, SECTOR.format(polygon=SQUARE, entry="[10.0, 10.0]"))
    cfg = load_config(DEFAULT_SCENARIO, path).scenario
    assert [s.sector_id for s in cfg.sectors] == ["A"]
    assert cfg.lost_person.walkers == 25000  # tables still merge key by key


def test_missing_file_and_bad_toml_are_reported(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "nope.toml")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(_write(tmp_path, "[area\n"))


def test_geotiff_path_is_relative_to_the_file_that_sets_it(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    scenario_dir = tmp_path / "incident"
    scenario_dir.mkdir()
    relative = scenario_dir / "scenario.toml"
    relative.write_text('[terrain]\nsource = "geotiff"\ngeotiff_path = "dems/tile.tif"\n')
    absolute = tmp_path / "absolute.toml"
    absolute.write_text(f'[terrain]\nsource = "geotiff"\ngeotiff_path = "{tmp_path / "elsewhere.tif"}"\n')
    monkeypatch.chdir(tmp_path)
    assert load_config("incident/scenario.toml").scenario.terrain.geotiff_path == str(scenario_dir / "dems/tile.tif")
    assert load_config(absolute).scenario.terrain.geotiff_path == str(tmp_path / "elsewhere.tif")
    # a later file that does not name the DEM keeps the earlier file's (already anchored) path
    later = tmp_path / "later.toml"
    later.write_text("[area]\nsize_x_m = 300.0\n")
    assert load_config(relative, later).scenario.terrain.geotiff_path == str(scenario_dir / "dems/tile.tif")
    # programmatic overrides have no file: their paths stay as given (relative to the working directory)
    over = {"terrain": {"source": "geotiff", "geotiff_path": "cwd.tif"}}
    assert load_config(overrides=over).scenario.terrain.geotiff_path == "cwd.tif"


def test_the_evaluation_sets_load_and_other_is_the_third_model() -> None:
    paper = load_config(DEFAULT_SCENARIO).evaluation
    assert paper.robustness.people == ("agent", "agent_alt", "ring")  # the planner uses "dynamic"
    assert paper.robustness.detection == ("calibrated", "uncalibrated")
    assert paper.robustness.searchers[0] == "anticipated"
    assert set(paper.robustness.searchers[1:]) <= set(paper.searcher_deviations)
    assert paper.detection.uav_curve == "gaussian" and paper.detection_uncalibrated.uav_curve == "logistic"
    assert paper.detection_uncalibrated.uav_p_max < paper.detection.uav_p_max
    assert paper.agent_alt.mobile_time_shape != paper.agent.mobile_time_shape


def test_other_people_are_the_model_neither_the_planner_nor_the_agent_uses(tmp_path: Path) -> None:
    text = '[evaluation.robustness]\npeople = ["agent", "other"]\n'
    wide = load_config(DEFAULT_SCENARIO.parent / "wide.toml", _write(tmp_path, text))
    assert wide.evaluation.robustness.people == ("agent", "dynamic")  # the planner uses "ring"
    ring = wide.scenario.lost_person.ring
    assert ring is not None and wide.evaluation.agent_alt.mobile_time_scale_s != ring.mobile_time_scale_s
    default = load_config(_write(tmp_path, text))  # the default scenario defines no ring distances
    assert default.evaluation.robustness.people == ("agent",)


UNCAL = "evaluation.detection_uncalibrated"
LATE = "evaluation.searchers.late_slow"


@pytest.mark.parametrize(
    "text, key, fragment",
    [
        ('[evaluation]\nuav_curve = "step"\n', "evaluation.uav_curve", "gaussian"),
        ("[evaluation]\nuav_logistic_width_m = 0.0\n", "evaluation.uav_logistic_width_m", "> 0 m"),
        ("[evaluation]\nbound_people = 0\n", "evaluation.bound_people", ">= 1"),
        ("[evaluation]\nbound_cell_m = -35.0\n", "evaluation.bound_cell_m", "> 0 m"),
        ("[evaluation.detection_uncalibrated]\nuav_p_max = 1.5\n", f"{UNCAL}.uav_p_max", "1.5"),
        ("[evaluation.agent_alt]\nweights = [1.0, 0.0]\n", "evaluation.agent_alt.weights", "6 weights"),
        ("[evaluation.agent_alt]\nmobile_time_shape = -1.0\n", "evaluation.agent_alt.mobile_time_shape", "> 0"),
        ("[evaluation.searchers.late_slow]\nspeed_factor = -1.0\n", f"{LATE}.speed_factor", "> 0"),
        ('[evaluation.searchers.late_slow]\nsector_order = "random"\n', f"{LATE}.sector_order", "reversed"),
        ("[evaluation.searchers.late_slow]\nstart_delay_s = -5.0\n", f"{LATE}.start_delay_s", ">= 0 s"),
        ('[evaluation.robustness]\nsearchers = ["anticipated", "lost"]\n', "evaluation.robustness.searchers", "'lost'"),
        ('[evaluation.robustness]\npeople = ["dynamic"]\n', "evaluation.robustness.people", "must differ"),
        ('[evaluation.robustness]\npeople = ["martian"]\n', "evaluation.robustness.people", "'martian'"),
        ('[evaluation.robustness]\ndetection = ["perfect"]\n', "evaluation.robustness.detection", "'perfect'"),
        ("[evaluation.patterns]\nstar_sets = [0]\n", "evaluation.patterns.star_sets", "integers >= 1"),
        ("[evaluation.patterns]\naltitudes_m = []\n", "evaluation.patterns.altitudes_m", "non-empty"),
        ('[evaluation.patterns]\ndatums = ["peak"]\n', "evaluation.patterns.datums", "centroid"),
        ("[evaluation.searchers.lost]\nspeed_factor = 1.0\n", "evaluation.searchers.lost", "unknown key"),
    ],
)
def test_bad_evaluation_values_name_the_key(tmp_path: Path, text: str, key: str, fragment: str) -> None:
    with pytest.raises(ConfigError) as err:
        load_config(DEFAULT_SCENARIO, _write(tmp_path, text))
    assert err.value.key == key
    assert fragment in str(err.value)


def test_the_evaluation_datums_are_the_patterns() -> None:
    from gcs.config.evaluation import DATUMS
    from planner.pattern_fit import DATUMS as PATTERN_DATUMS

    assert DATUMS == PATTERN_DATUMS


@pytest.mark.parametrize(
    "text, key, fragment",
    [
        ("[service.telemetry]\npublish_interval_s = 0.2\n", "service.telemetry.publish_interval_s", "at most 2 Hz"),
        ("[service.telemetry]\nposition_rate_hz = 0.0\n", "service.telemetry.position_rate_hz", "> 0"),
        ("[service.telemetry]\ntrack_min_move_m = -1.0\n", "service.telemetry.track_min_move_m", ">= 0"),
        ("[service.telemetry]\nrate_hz = 2.0\n", "service.telemetry.rate_hz", "unknown key"),
    ],
)
def test_bad_telemetry_settings_name_the_key(tmp_path: Path, text: str, key: str, fragment: str) -> None:
    with pytest.raises(ConfigError) as err:
        load_config(DEFAULT_SCENARIO, _write(tmp_path, text))
    assert err.value.key == key and fragment in str(err.value)


def test_telemetry_settings_are_read_from_the_file(tmp_path: Path) -> None:
    text = "[service.telemetry]\nfollow = false\npublish_interval_s = 1.0\ntrack_flush_interval_s = 30.0\n"
    telemetry = load_config(DEFAULT_SCENARIO, _write(tmp_path, text)).service.telemetry
    assert (telemetry.follow, telemetry.publish_interval_s, telemetry.track_flush_interval_s) == (False, 1.0, 30.0)
    assert telemetry.position_rate_hz == load_config().service.telemetry.position_rate_hz  # the rest: defaults
