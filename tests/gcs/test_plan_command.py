"""``sar-gcs plan``: the plan.geojson contract, the GeoTIFFs beside it, and error exits."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rasterio

from gcs.cli import main
from gcs.commands import plan as plan_command
from gcs.config.load import DEFAULT_SCENARIO
from gcs.geo.dem import read_dem_file
from gcs.geo.geodetic import LocalFrame
from gcs.outputs.plan_geojson import plan_document, read_plan
from gcs.planning.run import plan_scenario
from gcs.planning.types import PlanOutcome
from planner.grid import GridSpec
from planner.scenario import GeoOrigin

SMALL = """
[scenario]
name = "small"
search_start_s = 300.0
search_duration_s = 900.0
[area]
size_x_m = 300.0
size_y_m = 300.0
[lost_person]
lkp_enu_m = [150.0, 150.0]
walkers = 3000
[planner]
time_budget_s = 0.5
seed_altitudes_m = [40.0]
[[sectors]]
sector_id = "A"
polygon_enu_m = [[0.0, 0.0], [300.0, 0.0], [300.0, 300.0], [0.0, 300.0]]
entry_enu_m = [10.0, 10.0]
exit_enu_m = [290.0, 290.0]
searcher_count = 1
searcher_speed_m_s = 1.4
[[no_fly_zones]]
zone_id = "mast"
centre_enu_m = [200.0, 100.0]
radius_m = 25.0
[[uav.vehicles]]
uav_id = "uav1"
start_enu_m = [10.0, 10.0]
end_enu_m = [290.0, 290.0]
path_length_budget_m = 900.0
"""


@pytest.fixture(scope="module")
def planned_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, PlanOutcome]:
    """``sar-gcs plan`` on the small scenario: its output directory and the outcome it planned."""
    d = tmp_path_factory.mktemp("plan")
    scenario = d / "small.toml"
    scenario.write_text(SMALL)
    outcomes: list[PlanOutcome] = []

    def spy(*args: Any, **kwargs: Any) -> PlanOutcome:
        outcomes.append(plan_scenario(*args, **kwargs))
        return outcomes[-1]

    args = ["plan", "--scenario", str(DEFAULT_SCENARIO), "--config", str(scenario), "--out", str(d / "out")]
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(plan_command, "plan_scenario", spy)
        assert main(args) == 0
    (outcome,) = outcomes
    return d / "out", outcome


@pytest.fixture(scope="module")
def planned(planned_run: tuple[Path, PlanOutcome]) -> Path:
    return planned_run[0]


def test_the_written_plan_is_the_document_built_from_the_outcome(planned_run: tuple[Path, PlanOutcome]) -> None:
    out, outcome = planned_run
    written = (out / "plan.geojson").read_text()
    assert written == json.dumps(plan_document(outcome), allow_nan=False) + "\n"
    props = json.loads(written)["properties"]
    assert list(props) == [  # the documented top-level properties, in a fixed order
        "format", "scenario", "origin_lat_deg", "origin_lon_deg", "search_start_s", "vertical_datum", "wind",
        "risk", "risk_pct_of_no_uav", "planning_time_s", "seed", "method", "stopped_early", "risk_kind",
    ]  # fmt: skip
    assert props["planning_time_s"] == outcome.planning_time_s and props["seed"] == outcome.seed == 0
    assert props["risk_kind"] == outcome.risk_kind == "weighted" and props["method"] == "pos"  # [planner] method
    assert outcome.uav_ids == ("uav1",) and outcome.context.params.adam.time_budget_s == 0.5


def test_plan_geojson_holds_the_documented_features_and_properties(planned: Path) -> None:
    doc = json.loads((planned / "plan.geojson").read_text())
    assert doc["type"] == "FeatureCollection"
    props = doc["properties"]
    for key in ("scenario", "risk", "risk_pct_of_no_uav", "planning_time_s", "seed"):
        assert key in props
    assert props["scenario"] == "small" and 0 < props["risk_pct_of_no_uav"] < 100
    kinds = sorted({f["properties"]["kind"] for f in doc["features"]})
    assert kinds == ["lkp", "no_fly", "searcher_path", "sector", "uav_path"]
    uav = next(f for f in doc["features"] if f["properties"]["kind"] == "uav_path")
    p = uav["properties"]
    assert p["uav_id"] == "uav1" and len(p["times_s"]) == len(p["alt_agl_m"]) == len(uav["geometry"]["coordinates"])
    assert np.all(np.diff(p["times_s"]) > 0) and p["length_m"] <= 900.0
    no_fly = next(f for f in doc["features"] if f["properties"]["kind"] == "no_fly")
    assert no_fly["properties"] == {"kind": "no_fly", "zone_id": "mast", "radius_m": 25.0}


def test_heights_are_terrain_plus_agl_and_the_path_avoids_the_zone(planned: Path) -> None:
    plan = read_plan(planned / "plan.geojson")
    origin = GeoOrigin(plan.properties["origin_lat_deg"], plan.properties["origin_lon_deg"])
    frame = LocalFrame(origin)
    terrain = read_dem_file(planned / "terrain.tif", GridSpec.from_extent(300.0, 300.0, 10.0), frame, "EGM96")
    path = plan.uav("uav1")
    xy = frame.to_enu_m(path.lon_deg, path.lat_deg)
    assert np.allclose(path.alt_amsl_m, terrain.elevation_at(xy) + path.alt_agl_m, atol=0.05)
    assert np.linalg.norm(xy - [200.0, 100.0], axis=1).min() > 25.0
    assert path.alt_agl_m.min() >= 15.0 - 1e-6


def test_heatmap_geotiff_is_the_planning_belief(planned: Path) -> None:
    with rasterio.open(planned / "heatmap.tif") as ds:
        p = ds.read(1)
        assert ds.crs is not None and ds.shape == (30, 30)
    assert 0.5 < float(p.sum()) <= 1.0 + 1e-5 and float(p.min()) >= 0.0
    assert (planned / "plan.png").stat().st_size > 10_000 and (planned / "plan3d.png").stat().st_size > 10_000


def test_bad_scenario_exits_with_a_message_naming_the_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(SMALL.replace("path_length_budget_m = 900.0", "path_length_budget_m = 100.0"))
    assert main(["plan", "--scenario", str(DEFAULT_SCENARIO), "--config", str(bad), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "uav.vehicles[0].path_length_budget_m" in err and "straight line" in err
