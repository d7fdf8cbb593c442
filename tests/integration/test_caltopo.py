"""A CalTopo/SARTopo export put as it is: through the ``sectors`` key and through ``sar-gcs put sectors FILE``,
against a live daemon on loopback Zenoh."""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from gcs import cli
from gcs.service.client import Client, PutItem
from gcs.service.daemon import Daemon
from gcs.service.embedded import RunningDaemon
from tests.integration.conftest import daemon_app, endpoint

EXPORT = Path(__file__).resolve().parents[1] / "fixtures" / "caltopo_export.json"


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, RunningDaemon]]:
    ep = endpoint()
    app = daemon_app(tmp_path_factory.mktemp("caltopo"), ("key", "cli"), listen=ep)
    with RunningDaemon(Daemon(app)) as running:
        yield ep, running


def test_the_sectors_key_takes_an_exported_assignment(
    served: tuple[str, RunningDaemon], open_client: Callable[..., Client]
) -> None:
    features = json.loads(EXPORT.read_text())["features"]
    a101 = next(f for f in features if f["properties"].get("number") == "101")
    line = next(f for f in features if f["properties"].get("number") == "104")
    client = open_client(served[1].daemon.app, "key")
    acks = client.put_many(
        [PutItem("sectors", "101", json.dumps(a101).encode()), PutItem("sectors", "104", json.dumps(line).encode())],
        raise_on_error=False,
    )
    assert acks[0]["ok"] and not acks[1]["ok"]
    assert (acks[1]["code"], acks[1]["field"]) == ("invalid_geojson", "geometry.type")
    (sector,) = client.status()["sectors"]
    assert (sector["sector_id"], sector["title"], sector["status"]) == ("101", "A 101", "INPROGRESS")
    assert (sector["searcher_count"], sector["searcher_speed_m_s"]) == (3, 0.8)  # teamSize, GROUND
    assert (sector["entry"], sector["exit"]) == ([-80.578, 37.1962], [-80.5757, 37.1998])


def test_put_sectors_takes_the_whole_export_and_lists_what_it_skipped(
    served: tuple[str, RunningDaemon], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(cli, "configure_logging", lambda level: None)
    common = ["--connect", served[0], "--incident", "cli"]
    assert cli.main(["put", "sectors", str(EXPORT), *common]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[:5] == [
        "skipped features[0] (Folder 'Assignments OP1'): not a polygon Assignment, an LKP point or a no-fly zone",
        "skipped features[4] (Assignment 'D 104'): a LineString assignment has no area to plan around (not a sector)",
        "skipped features[6] (Marker 'Helibase'): not a polygon Assignment, an LKP point or a no-fly zone",
        "skipped features[9] (Shape 'Old logging road'): not a polygon Assignment, an LKP point or a no-fly zone",
        "this file also puts: lkp, nofly",
    ]
    assert [line.split(":")[0] for line in lines[5:]] == [
        "sectors 101", "sectors B", "sectors 103", "lkp lkp", "nofly NFZ-radio-mast", "nofly No-fly",
    ]  # fmt: skip
    assert all("accepted (incident revision" in line for line in lines[5:])
    assert cli.main(["request", "status", *common]) == 0
    status = json.loads(capsys.readouterr().out)
    sectors = {s["sector_id"]: s for s in status["sectors"]}
    assert sorted(sectors) == ["101", "103", "B"]
    assert (sectors["B"]["searcher_count"], sectors["B"]["searcher_speed_m_s"], sectors["B"]["status"]) == (
        2,
        1.0,
        "DRAFT",
    )
    assert sectors["101"]["entry"] == [-80.5757, 37.1998]  # the vertex nearest the export's LKP marker
    assert status["lkp"]["position"] == [-80.575, 37.1985]
    zones = {z["zone_id"]: z for z in status["nofly"]}
    assert zones["NFZ-radio-mast"]["radius_m"] == 150.0 and set(zones) == {"NFZ-radio-mast", "No-fly:-substation"}
    assert status["missing"] == ["dem", "fleet"]
