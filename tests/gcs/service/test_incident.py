"""Incident assembly: inputs in WGS84 -> the planner's Scenario (area, frame, terrain, vehicles, lost person)."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from gcs.config.load import AppConfig
from gcs.config.service import SubjectCategory
from gcs.planning.world import build_scenario
from gcs.service.client import PutItem
from gcs.service.incident import Assembler
from gcs.service.protocol import Code, ServiceError
from planner.flight import Wind
from tests.gcs.service.helpers import encode, sector, state_of


def assembler(app: AppConfig, items: list[PutItem], **service: object) -> Assembler:
    tiles = {it.item_id: it.payload for it in items if it.kind == "dem"}
    svc = replace(app.service, **service) if service else app.service  # type: ignore[arg-type]
    return Assembler(app.scenario, svc, (), lambda _incident, tile_id: tiles.get(tile_id))


def test_the_paper_scenario_comes_back_from_its_inputs(paper_app: AppConfig, paper_items: list[PutItem]) -> None:
    a = assembler(paper_app, paper_items).assemble(state_of(paper_items))
    paper = build_scenario(paper_app.scenario)
    s = a.inputs.scenario
    # The DEM tile is exactly the paper's area, so the margin is clipped away: same grid, same origin.
    assert s.grid == paper.grid
    assert (s.origin.lat_deg, s.origin.lon_deg) == pytest.approx((paper.origin.lat_deg, paper.origin.lon_deg), abs=1e-9)
    np.testing.assert_allclose(s.terrain.elevation_amsl_m, paper.terrain.elevation_amsl_m, atol=1e-3)
    assert a.mosaic.coverage_fraction == 1.0 and a.mosaic.tile_coverage == {"terrain": 1.0}
    for mine, theirs in zip(s.sectors, paper.sectors, strict=True):
        np.testing.assert_allclose(mine.polygon_enu_m, theirs.polygon_enu_m, atol=0.01)
        np.testing.assert_allclose(mine.entry_enu_m, theirs.entry_enu_m, atol=0.01)
    assert [z.zone_id for z in s.no_fly_zones] == ["mast", "powerline-pylon"]
    np.testing.assert_allclose(s.lkp_enu_m, paper.lkp_enu_m, atol=0.01)
    uavs = {u.uav_id: u for u in s.uav_team.uavs}
    for theirs in paper.uav_team.uavs:
        np.testing.assert_allclose(uavs[theirs.uav_id].start_enu_m, theirs.start_enu_m, atol=0.01)
        np.testing.assert_allclose(uavs[theirs.uav_id].end_enu_m, theirs.end_enu_m, atol=0.01)
    # air time = endurance x (1 - [uav] reserve) = 1200 s x 0.8; less the climb to and descent from the middle of
    # the altitude band (67.5 m at 3 and 2 m/s), flown at 8 m/s in no wind
    u1 = uavs["uav1"]
    assert (u1.endurance_s, u1.reserve_fraction, u1.air_time_budget_s) == (1200.0, 0.2, 960.0)
    assert u1.path_length_budget_m == pytest.approx(8.0 * (960.0 - 67.5 / 3.0 - 67.5 / 2.0))
    assert s.name == "t" and a.lost_person_model == "dynamic"
    assert a.inputs.lost_person.model == "dynamic" and a.inputs.searchers == paper_app.scenario.searchers
    np.testing.assert_array_equal(a.inputs.lost_person.lkp_enu_m, s.lkp_enu_m)  # one LKP, not two


def test_without_launch_points_vehicles_take_turns_at_the_sector_entries(
    paper_app: AppConfig, paper_items: list[PutItem]
) -> None:
    items = [it for it in paper_items if it.kind != "fleet"]
    items += [
        PutItem("fleet", f"u{i}", encode({"connection_url": "udpin://0.0.0.0:1", "system_id": i, "autopilot": "px4"}))
        for i in (1, 2, 3)
    ]
    s = assembler(paper_app, items).assemble(state_of(items)).inputs.scenario
    a, b = s.sectors
    starts = [u.start_enu_m.tolist() for u in s.uav_team.uavs]
    ends = [u.end_enu_m.tolist() for u in s.uav_team.uavs]
    assert starts == [a.entry_enu_m.tolist(), b.entry_enu_m.tolist(), a.entry_enu_m.tolist()]
    assert ends == [a.exit_enu_m.tolist(), b.exit_enu_m.tolist(), a.exit_enu_m.tolist()]


def test_a_wider_dem_lets_the_margin_grow_the_area(paper_app: AppConfig, paper_items: list[PutItem]) -> None:
    """With the sectors shrunk to a 100 m square in the middle, the area is that square plus the margin."""
    from gcs.geo.geodetic import LocalFrame

    frame = LocalFrame(paper_app.scenario.origin)
    ring = frame.to_wgs84_deg(np.array([[150, 150], [250, 150], [250, 250], [150, 250], [150, 150]])).tolist()
    small = sector(ring=ring, entry=ring[0], exit=ring[2])
    items = [it for it in paper_items if it.kind not in ("sectors", "nofly")] + [PutItem("sectors", "S", encode(small))]
    a = assembler(paper_app, items, area=replace(paper_app.service.area, margin_m=50.0)).assemble(state_of(items))
    # the square, the LKP (200, 200) and the staging point (200, 10): x 150..250 -> 100..300 with the margin,
    # y 10..250 -> 0..300 (the DEM ends at 0), 10 m cells and 1 m of padding
    assert a.inputs.scenario.grid.n_x == 21 and a.inputs.scenario.grid.n_y == 31
    tight = assembler(paper_app, items, area=replace(paper_app.service.area, margin_m=0.0))
    g = tight.assemble(state_of(items)).inputs.scenario.grid
    assert (g.n_x, g.n_y) == (11, 25)  # x 150..250, y 10..250 and 1 m of padding: no margin


def test_a_sector_beyond_the_dem_is_named(paper_app: AppConfig, paper_items: list[PutItem]) -> None:
    from gcs.geo.geodetic import LocalFrame

    frame = LocalFrame(paper_app.scenario.origin)
    ring = frame.to_wgs84_deg(np.array([[300, 300], [500, 300], [500, 500], [300, 500], [300, 300]])).tolist()
    far = PutItem("sectors", "far", encode(sector(ring=ring, entry=ring[0], exit=ring[2])))
    with pytest.raises(ServiceError) as info:
        assembler(paper_app, paper_items).assemble(state_of([*paper_items, far]))
    assert info.value.code == Code.OUTSIDE_TERRAIN and "sector 'far'" in info.value.message


def test_missing_inputs_and_unknown_vehicles(paper_app: AppConfig, paper_items: list[PutItem]) -> None:
    with pytest.raises(ServiceError) as info:
        assembler(paper_app, paper_items).assemble(state_of(paper_items, skip=("lkp", "dem")))
    assert info.value.code == Code.NOT_READY and "lkp, dem" in info.value.message
    with pytest.raises(ServiceError) as info:
        assembler(paper_app, paper_items).assemble(state_of(paper_items), uav_ids=("uav1", "uav9"))
    assert info.value.code == Code.UNKNOWN_UAV and "uav9" in info.value.message
    chosen = assembler(paper_app, paper_items).assemble(state_of(paper_items), uav_ids=("uav2",))
    assert [u.uav_id for u in chosen.inputs.scenario.uav_team.uavs] == ["uav2"]


def test_the_subject_category_selects_ring_statistics(paper_app: AppConfig, paper_items: list[PutItem]) -> None:
    import json

    items = [it for it in paper_items if it.kind != "lkp"]
    lkp = json.loads(next(it for it in paper_items if it.kind == "lkp").payload)
    lkp["properties"].update(subject_category="test-walker", search_start_s=300.0)
    items.append(PutItem("lkp", "lkp", encode(lkp)))
    category = SubjectCategory("test-walker", (0.1, 0.2, 0.3, 0.5), 1000.0, 0.9)
    service = replace(paper_app.service, subject_categories=(category,))
    a = Assembler(
        paper_app.scenario, service, (), lambda _i, _t: next(it.payload for it in paper_items if it.kind == "dem")
    ).assemble(state_of(items))
    lp = a.inputs.lost_person
    assert lp.model == "ring" and lp.ring is not None and lp.ring.distance_quantiles_km == (0.1, 0.2, 0.3, 0.5)
    assert lp.ring.mobile_time_scale_s == 1000.0 and a.lost_person_model == "ring (test-walker)"
    assert a.inputs.scenario.timing.search_start_s == 300.0


def _with(items: list[PutItem], *more: PutItem) -> list[PutItem]:
    replaced = {(m.kind, m.item_id) for m in more}
    return [it for it in items if (it.kind, it.item_id) not in replaced] + list(more)


def _registration(items: list[PutItem], uav_id: str, **changes: object) -> PutItem:
    reg = json.loads(next(it.payload for it in items if it.kind == "fleet" and it.item_id == uav_id))
    return PutItem("fleet", uav_id, encode({**reg, **changes}))


def test_the_incident_wind_and_the_registered_limits_reach_the_scenario(
    paper_app: AppConfig, paper_items: list[PutItem]
) -> None:
    calm = assembler(paper_app, paper_items).assemble(state_of(paper_items)).inputs.scenario
    assert calm.wind == paper_app.scenario.wind == Wind()  # no wind put: [scenario] wind_*
    fw = _registration(paper_items, "uav2", min_turn_radius_m=45.0, max_climb_m_s=4.0)
    items = _with(paper_items, fw, PutItem("wind", "wind", b'{"speed_m_s": 5.0, "from_deg": 0.0}'))
    s = assembler(paper_app, items).assemble(state_of(items)).inputs.scenario
    assert s.wind == Wind(5.0, 0.0)
    uavs = {u.uav_id: u for u in s.uav_team.uavs}
    assert (uavs["uav2"].limits.min_turn_radius_m, uavs["uav2"].limits.max_climb_m_s) == (45.0, 4.0)
    assert uavs["uav1"].limits == paper_app.scenario.uav_defaults.limits
    before = {u.uav_id: u.path_length_budget_m for u in calm.uav_team.uavs}
    # uav1 flies north (10, 10) -> (190, 390) into a north wind: its air time covers less path than in calm air
    assert uavs["uav1"].path_length_budget_m < before["uav1"]


def test_a_sortie_that_cannot_fit_names_the_vehicle_or_the_wind(
    paper_app: AppConfig, paper_items: list[PutItem]
) -> None:
    short = _with(paper_items, _registration(paper_items, "uav3", endurance_s=60.0))
    with pytest.raises(ServiceError) as info:
        assembler(paper_app, short).assemble(state_of(short))
    err = info.value
    assert (err.code, err.field, err.extra) == (Code.INVALID_VALUE, "fleet.uav3.endurance_s", {"uav_id": "uav3"})
    assert "uav3" in err.message and "48 s of air time" in err.message  # 60 s less the 20 % reserve
    gale = _with(paper_items, PutItem("wind", "wind", b'{"speed_m_s": 9.0, "from_deg": 90.0}'))
    with pytest.raises(ServiceError) as info:
        assembler(paper_app, gale).assemble(state_of(gale))
    assert (info.value.code, info.value.field) == (Code.INVALID_VALUE, "wind.speed_m_s")
    assert "9 m/s wind" in info.value.message and "airspeed is 8 m/s" in info.value.message
