"""Input validation: every refusal names a code and the offending field; valid inputs round-trip."""

from __future__ import annotations

import json

import pytest

from gcs.config.load import load_config
from gcs.errors import ConfigError
from gcs.service.intake import intake_rules, parse_fleet, parse_lkp, parse_nofly, parse_sector, parse_wind
from gcs.service.protocol import Code, ServiceError
from tests.gcs.service.helpers import LAT0, LON0, encode, sector, square

RULES = intake_rules(load_config())
LANES, VEHICLES = RULES.lanes_per_searcher, RULES.vehicles


def refused(fn, *args) -> ServiceError:  # type: ignore[no-untyped-def]
    with pytest.raises(ServiceError) as info:
        fn(*args)
    return info.value


def test_a_caltopo_style_assignment_becomes_a_sector() -> None:
    s = parse_sector("A12", encode(sector()), RULES)
    assert s.sector_id == "A12" and s.title == "A 12" and s.status == "PREPARED" and s.active
    assert len(s.ring_lonlat) == 4  # the closing vertex is dropped
    assert s.searcher_count == 2 and s.searcher_speed_m_s == 1.4 and s.lanes_per_searcher == 3
    w, south, e, n = s.bounds_lonlat()
    assert (w, south) == (LON0, LAT0) and e == pytest.approx(LON0 + 0.004)


def test_completed_sectors_are_kept_but_inactive() -> None:
    assert not parse_sector("A", encode(sector(status="completed")), RULES).active


@pytest.mark.parametrize(
    ("payload", "code", "field"),
    [
        (b"{not json", Code.MALFORMED, None),
        (b"\xff\xfe", Code.MALFORMED, None),
        (b'{"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [[[NaN, 1]]]}}', Code.MALFORMED, None),
        (b"[1, 2]", Code.MALFORMED, None),
        (encode({"type": "FeatureCollection", "features": []}), Code.INVALID_GEOJSON, "type"),
        (
            encode({**sector(), "geometry": {"type": "LineString", "coordinates": [[0, 0], [1, 1]]}}),
            Code.INVALID_GEOJSON,
            "geometry.type",
        ),
        (
            encode(sector(ring=[[LON0, 95.0], [LON0 + 0.01, LAT0], [LON0, LAT0 + 0.01], [LON0, 95.0]])),
            Code.INVALID_VALUE,
            "geometry.coordinates[0][0][1]",
        ),
        (
            encode(sector(ring=[[LON0, LAT0], ["x", LAT0], [LON0, LAT0 + 0.01], [LON0, LAT0]])),
            Code.INVALID_VALUE,
            "geometry.coordinates[0][1][0]",
        ),
        (
            encode(
                sector(
                    ring=[
                        [LON0, LAT0],
                        [LON0 + 0.004, LAT0 + 0.004],
                        [LON0 + 0.004, LAT0],
                        [LON0, LAT0 + 0.004],
                        [LON0, LAT0],
                    ]
                )
            ),
            Code.INVALID_GEOMETRY,
            "geometry.coordinates",
        ),
        (
            encode(sector(ring=[[LON0, LAT0], [LON0 + 0.004, LAT0], [LON0, LAT0]])),
            Code.INVALID_GEOMETRY,
            "geometry.coordinates",
        ),
        (encode(sector(entry=[LON0 - 0.01, LAT0])), Code.INVALID_GEOMETRY, "properties.entry"),
        (encode(sector(exit=[LON0 + 0.002])), Code.INVALID_GEOJSON, "properties.exit"),
        (encode(sector(searcher_count=-1)), Code.INVALID_VALUE, "properties.searcher_count"),
        (encode(sector(searcher_speed_m_s=0)), Code.INVALID_VALUE, "properties.searcher_speed_m_s"),
        (encode(sector(status="LOST")), Code.INVALID_VALUE, "properties.status"),
    ],
)
def test_bad_sectors_are_refused_with_code_and_field(payload: bytes, code: str, field: str | None) -> None:
    err = refused(parse_sector, "A", payload, RULES)
    assert (err.code, err.field) == (code, field), err.message
    assert err.message


def test_missing_project_properties_come_from_the_caltopo_rules() -> None:
    doc = sector()
    for name in ("searcher_speed_m_s", "searcher_count", "entry", "exit"):
        del doc["properties"][name]
    s = parse_sector("A", encode(doc), RULES)
    caltopo = RULES.caltopo
    assert (s.searcher_count, s.searcher_speed_m_s) == (caltopo.default_team_size, caltopo.default_speed_m_s)
    assert s.entry_lonlat in s.ring_lonlat and s.exit_lonlat in s.ring_lonlat and s.entry_lonlat != s.exit_lonlat
    doc["properties"]["teamSize"] = "x4"
    err = refused(parse_sector, "A", encode(doc), RULES)
    assert (err.code, err.field) == (Code.INVALID_VALUE, "properties.teamSize")


def test_no_fly_point_and_polygon() -> None:
    point = {
        "type": "Feature",
        "geometry": {"type": "Point", "coordinates": [LON0, LAT0]},
        "properties": {"radius_m": 30},
    }
    z = parse_nofly("mast", encode(point))
    assert z.centre_lonlat == (LON0, LAT0) and z.radius_m == 30.0
    poly = {"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [square(size_deg=0.001)]}}
    circle = parse_nofly("yard", encode(poly))
    # the enclosing circle of a ~76 m x 111 m rectangle: centre in the middle, radius half the diagonal (~67 m)
    assert circle.centre_lonlat == pytest.approx((LON0 + 0.0005, LAT0 + 0.0005), abs=1e-6)
    assert 60 < circle.radius_m < 75
    del point["properties"]["radius_m"]
    assert refused(parse_nofly, "x", encode(point)).field == "properties.radius_m"


def test_lkp_with_subject_category_and_search_start() -> None:
    doc = {
        "type": "Feature",
        "geometry": {"type": "Point", "coordinates": [LON0, LAT0]},
        "properties": {"subject_category": "hiker", "search_start_s": 600},
    }
    lkp = parse_lkp(encode(doc))
    assert lkp.lonlat == (LON0, LAT0) and lkp.subject_category == "hiker" and lkp.search_start_s == 600.0
    doc["properties"]["search_start_s"] = -1
    assert refused(parse_lkp, encode(doc)).field == "properties.search_start_s"
    doc["geometry"]["coordinates"] = [200.0, 0.0]
    assert refused(parse_lkp, encode(doc)).field == "geometry.coordinates[0]"


def test_lkp_times_give_the_search_start_and_must_agree() -> None:
    def lkp(**props: object) -> bytes:
        return encode(
            {"type": "Feature", "geometry": {"type": "Point", "coordinates": [LON0, LAT0]}, "properties": props}
        )

    seen = "2026-05-01T08:00:00Z"
    a = parse_lkp(lkp(time_utc=seen, search_start_utc="2026-05-01T10:30:00+02:00"))  # 08:30 UTC
    assert a.search_start_s == 1800.0 and a.time_us == 1777622400 * 1_000_000
    assert parse_lkp(lkp(time_utc=seen, search_start_s=1800, search_start_utc="2026-05-01T08:30:00Z")) == a
    assert parse_lkp(lkp(time_utc=seen)).search_start_s is None  # the configured one
    assert parse_lkp(lkp(search_start_s=60)).time_us is None  # no clock: as before
    cases = [
        (lkp(time_utc=seen, search_start_s=60, search_start_utc="2026-05-01T08:30:00Z"), "properties.search_start_s"),
        (lkp(search_start_utc="2026-05-01T08:30:00Z"), "properties.search_start_utc"),  # needs time_utc
        (lkp(time_utc=seen, search_start_utc="2026-05-01T07:00:00Z"), "properties.search_start_utc"),  # before
        (lkp(time_utc="2026-05-01T08:00:00"), "properties.time_utc"),  # no zone
        (lkp(time_utc=12), "properties.time_utc"),
    ]
    for payload, field in cases:
        err = refused(parse_lkp, payload)
        assert (err.code, err.field) == (Code.INVALID_VALUE, field)


def test_fleet_registration() -> None:
    reg = {
        "connection_url": "udpin://0.0.0.0:14540",
        "system_id": 3,
        "autopilot": "ardupilot",
        "speed_m_s": 10,
        "endurance_s": 900,
        "launch": [LON0, LAT0],
    }
    v = parse_fleet("uav3", json.dumps(reg).encode(), VEHICLES)
    assert v.vehicle.uav_id == "uav3" and v.vehicle.autopilot == "ardupilot" and v.vehicle.system_id == 3
    assert v.launch_lonlat == (LON0, LAT0) and v.recovery_lonlat is None
    for change, field in (
        ({"autopilot": "inav"}, "autopilot"),
        ({"system_id": 300}, "system_id"),
        ({"colour": "red"}, "colour"),
        ({"connection_url": "14540"}, "connection_url"),
    ):
        assert refused(parse_fleet, "uav3", encode({**reg, **change}), VEHICLES).field == field


def test_omitted_keys_take_the_configured_defaults(tmp_path) -> None:  # type: ignore[no-untyped-def]
    override = tmp_path / "defaults.toml"
    override.write_text(
        'fleet = [{uav_id = "u1", connection_url = "udpin://0.0.0.0:14540", system_id = 1, autopilot = "px4"}]\n'
        "[fleet_defaults]\nspeed_m_s = 11.0\nendurance_s = 600.0\n[searchers]\nlanes_per_searcher = 5\n"
    )
    app = load_config(override)
    assert (app.fleet[0].speed_m_s, app.fleet[0].endurance_s) == (11.0, 600.0)
    rules = intake_rules(app)
    reg = {"connection_url": "udpin://0.0.0.0:14540", "system_id": 3, "autopilot": "px4"}
    vehicle = parse_fleet("uav3", encode(reg), rules.vehicles).vehicle
    assert (vehicle.speed_m_s, vehicle.endurance_s) == (11.0, 600.0)
    assert (VEHICLES.speed_m_s, VEHICLES.endurance_s) == (8.0, 1200.0)  # config/default.toml
    doc = sector()
    assert "lanes_per_searcher" not in doc["properties"]
    assert parse_sector("A", encode(doc), rules).lanes_per_searcher == 5
    assert parse_sector("A", encode(doc), RULES).lanes_per_searcher == 3


def test_a_registration_sets_airframe_limits_and_omitted_ones_are_the_uav_tables() -> None:
    reg = {"connection_url": "udpin://0.0.0.0:14540", "system_id": 4, "autopilot": "ardupilot"}
    fixed_wing = {**reg, "min_turn_radius_m": 60, "max_climb_m_s": 4.5, "min_separation_m": 80.0}
    lim = parse_fleet("fw1", encode(fixed_wing), VEHICLES).vehicle.limits
    assert (lim.min_turn_radius_m, lim.max_climb_m_s, lim.min_separation_m) == (60.0, 4.5, 80.0)
    assert (lim.max_descent_m_s, lim.min_vertical_separation_m) == (2.0, 15.0)  # [uav] in config/default.toml
    assert parse_fleet("mr1", encode(reg), VEHICLES).vehicle.limits == VEHICLES.limits
    for change, field in (
        ({"max_climb_m_s": 0}, "max_climb_m_s"),
        ({"max_descent_m_s": -1.0}, "max_descent_m_s"),
        ({"min_turn_radius_m": -5}, "min_turn_radius_m"),
        ({"min_separation_m": "far"}, "min_separation_m"),
        ({"min_vertical_separation_m": "1e999"}, "min_vertical_separation_m"),  # as a number: JSON's infinity
        ({"max_turn_rate_deg_s": 30}, "max_turn_rate_deg_s"),
    ):
        payload = encode({**reg, **change}).replace(b'"1e999"', b"1e999")
        err = refused(parse_fleet, "fw1", payload, VEHICLES)
        assert (err.code, err.field) == (Code.INVALID_VALUE, field), err
        assert err.message


def test_fleet_entries_and_registrations_default_to_the_uav_limits(tmp_path) -> None:  # type: ignore[no-untyped-def]
    fleet = 'fleet = [{uav_id = "u1", connection_url = "udpin://0.0.0.0:14540", system_id = 1, autopilot = "px4", '
    override = tmp_path / "limits.toml"
    override.write_text(fleet + "min_turn_radius_m = 40.0}]\n[uav]\nmax_climb_m_s = 5.0\nmin_separation_m = 50.0\n")
    app = load_config(override)
    (u1,) = app.fleet
    assert (u1.limits.min_turn_radius_m, u1.limits.max_climb_m_s, u1.limits.min_separation_m) == (40.0, 5.0, 50.0)
    reg = {"connection_url": "udpin://0.0.0.0:14540", "system_id": 3, "autopilot": "px4"}
    registered = parse_fleet("uav3", encode(reg), intake_rules(app).vehicles).vehicle.limits
    assert (registered.min_turn_radius_m, registered.max_climb_m_s, registered.min_separation_m) == (0.0, 5.0, 50.0)
    override.write_text(fleet + "max_climb_m_s = -2.0}]\n")
    with pytest.raises(ConfigError) as info:
        load_config(override)
    assert info.value.key == "fleet[0].max_climb_m_s" and "-2.0" in str(info.value)


def test_the_wind() -> None:
    wind = parse_wind(b'{"speed_m_s": 6.5, "from_deg": 270}')
    assert (wind.speed_m_s, wind.from_deg) == (6.5, 270.0)
    assert parse_wind(b'{"speed_m_s": 0, "from_deg": -45.0}').speed_m_s == 0.0  # calm; any finite bearing
    for payload, code, field in (
        (b'{"speed_m_s": -1, "from_deg": 0}', Code.INVALID_VALUE, "speed_m_s"),
        (b'{"speed_m_s": 1e999, "from_deg": 0}', Code.INVALID_VALUE, "speed_m_s"),
        (b'{"speed_m_s": 3, "from_deg": -1e999}', Code.INVALID_VALUE, "from_deg"),
        (b'{"speed_m_s": "5", "from_deg": 0}', Code.INVALID_VALUE, "speed_m_s"),
        (b'{"speed_m_s": true, "from_deg": 0}', Code.INVALID_VALUE, "speed_m_s"),
        (b'{"from_deg": 90}', Code.INVALID_VALUE, "speed_m_s"),
        (b'{"speed_m_s": 4}', Code.INVALID_VALUE, "from_deg"),
        (b'{"speed_m_s": 4, "from_deg": 90, "gust_m_s": 9}', Code.INVALID_VALUE, "gust_m_s"),
        (b'{"speed_m_s": NaN, "from_deg": 90}', Code.MALFORMED, None),
        (b"[4, 90]", Code.MALFORMED, None),
    ):
        err = refused(parse_wind, payload)
        assert (err.code, err.field) == (code, field), (payload, err)
        assert err.message
