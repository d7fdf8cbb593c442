"""CalTopo/SARTopo exports as they are: Assignments without this project's properties, and the export's split."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gcs.config.load import load_config
from gcs.errors import GcsError
from gcs.inputs.caltopo import split_export, titled
from gcs.service.intake import intake_rules, parse_nofly, parse_sector
from gcs.service.protocol import Code, ServiceError

EXPORT = Path(__file__).resolve().parents[2] / "fixtures" / "caltopo_export.json"
RULES = intake_rules(load_config())


def export() -> dict:  # type: ignore[type-arg]
    return json.loads(EXPORT.read_text())


def feature(title: str) -> dict:  # type: ignore[type-arg]
    return next(f for f in export()["features"] if (f["properties"] or {}).get("title") == title)


def refused(doc: dict) -> ServiceError:  # type: ignore[type-arg]
    with pytest.raises(ServiceError) as info:
        parse_sector("X", json.dumps(doc).encode(), RULES)
    return info.value


def test_an_exported_assignment_is_a_sector_as_it_is() -> None:
    s = parse_sector("101", json.dumps(feature("A 101")).encode(), RULES)
    assert (s.title, s.status, s.searcher_count, s.searcher_speed_m_s) == ("A 101", "INPROGRESS", 3, 0.8)
    assert len(s.ring_lonlat) == 4  # an open ring with a third coordinate
    # no entry/exit and no LKP: the vertex farthest from the vertex mean (ties: the first), then the farthest from it
    assert (s.entry_lonlat, s.exit_lonlat) == ((-80.578, 37.1962), (-80.5757, 37.1998))
    b = parse_sector("B", json.dumps(feature("B")).encode(), RULES)
    assert (b.searcher_count, b.searcher_speed_m_s) == (2, 1.0)  # teamSize "2", resourceType DOG


def test_project_properties_override_caltopos() -> None:
    doc = feature("A 101")
    doc["properties"].update(searcher_count=7, searcher_speed_m_s=0.5, entry=[-80.577, 37.197])
    s = parse_sector("101", json.dumps(doc).encode(), RULES)
    assert (s.searcher_count, s.searcher_speed_m_s, s.entry_lonlat) == (7, 0.5, (-80.577, 37.197))
    assert s.exit_lonlat == (-80.5757, 37.1998)  # the vertex farthest from the given entry


def test_a_multipolygon_gives_its_largest_part_and_an_unknown_resource_the_default_speed() -> None:
    doc = feature("C 103")
    s = parse_sector("103", json.dumps(doc).encode(), RULES)
    assert len(s.ring_lonlat) == 4 and (-80.572, 37.1985) in s.ring_lonlat
    assert (s.searcher_count, s.searcher_speed_m_s) == (RULES.caltopo.default_team_size, 1.2)  # HASTY
    doc["properties"]["resourceType"] = "SNOWMOBILE"
    assert parse_sector("103", json.dumps(doc).encode(), RULES).searcher_speed_m_s == RULES.caltopo.default_speed_m_s


@pytest.mark.parametrize(
    ("change", "code", "field"),
    [
        ({"teamSize": "three"}, Code.INVALID_VALUE, "properties.teamSize"),
        ({"teamSize": -2}, Code.INVALID_VALUE, "properties.teamSize"),
        ({"resourceType": 5}, Code.INVALID_VALUE, "properties.resourceType"),
        ({"status": "LOST"}, Code.INVALID_VALUE, "properties.status"),
    ],
)
def test_bad_caltopo_properties_are_named(change: dict, code: str, field: str) -> None:  # type: ignore[type-arg]
    doc = feature("A 101")
    doc["properties"].update(change)
    err = refused(doc)
    assert (err.code, err.field) == (code, field), err.message


def test_bad_assignment_geometry_is_refused_clearly() -> None:
    bowtie = feature("A 101")
    bowtie["geometry"]["coordinates"] = [
        [[-80.578, 37.1962], [-80.5757, 37.1998], [-80.5757, 37.1962], [-80.578, 37.1998]]
    ]
    err = refused(bowtie)
    assert (err.code, err.field) == (
        Code.INVALID_GEOMETRY,
        "geometry.coordinates",
    ) and "self-intersecting" in err.message
    line = refused(feature("D 104"))
    assert (line.code, line.field) == (Code.INVALID_GEOJSON, "geometry.type") and "line assignment" in line.message
    multi = feature("C 103")
    multi["geometry"]["coordinates"][1][0][2] = ["x", 37.1985]
    err = refused(multi)
    assert (err.code, err.field) == (Code.INVALID_VALUE, "geometry.coordinates[1][0][2][0]")


def test_the_export_splits_into_sectors_lkp_and_no_fly_zones() -> None:
    split = split_export(export(), RULES.caltopo, "export")
    assert [(i.kind, i.item_id) for i in split.items] == [
        ("sectors", "101"),
        ("sectors", "B"),
        ("sectors", "103"),
        ("lkp", "lkp"),
        ("nofly", "NFZ-radio-mast"),
        ("nofly", "No-fly:-substation"),
    ]
    assert [(s.index, s.feature_class, s.title) for s in split.skipped] == [
        (0, "Folder", "Assignments OP1"),
        (4, "Assignment", "D 104"),
        (6, "Marker", "Helibase"),
        (9, "Shape", "Old logging road"),
    ]
    a = split.items[0].feature["properties"]
    # with an LKP in the file: the entry is the vertex nearest it, the exit the vertex farthest from that entry
    assert (a["entry"], a["exit"]) == ([-80.5757, 37.1998], [-80.578, 37.1962])
    mast = split.items[4].feature
    assert mast["properties"] == {"radius_m": RULES.caltopo.nofly_marker_radius_m}
    assert parse_nofly("NFZ-radio-mast", json.dumps(mast).encode()).radius_m == 150.0
    for item in split.items[:3]:
        parse_sector(item.item_id, json.dumps(item.feature).encode(), RULES)  # the daemon accepts each


def test_two_features_for_one_id_refuse_the_file() -> None:
    doc = export()
    doc["features"].append(feature("A 101"))
    with pytest.raises(GcsError, match="would both put sectors '101'"):
        split_export(doc, RULES.caltopo, "export")


def test_titles_match_whole_words_case_insensitively() -> None:
    words = RULES.caltopo.lkp_words
    assert titled("lkp", words) and titled("PLS (car)", words) and titled("IPP-2", words)
    assert not titled("Helpless", words) and not titled("Plsx", words)
    assert titled("No-Fly mast", RULES.caltopo.nofly_words) and not titled("nofl", RULES.caltopo.nofly_words)
