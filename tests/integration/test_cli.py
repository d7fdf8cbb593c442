"""``sar-gcs put`` and ``sar-gcs request`` as an operator runs them (``gcs.cli.main``) against a live daemon."""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from gcs import cli
from gcs.service.client import PutItem
from gcs.service.daemon import Daemon
from gcs.service.embedded import RunningDaemon
from tests.integration.conftest import daemon_app, endpoint


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    ep = endpoint()
    app = daemon_app(tmp_path_factory.mktemp("cli"), ("ops",), listen=ep)
    with RunningDaemon(Daemon(app)):
        yield ep


@dataclass
class Done:
    returncode: int
    stdout: str
    stderr: str


@pytest.fixture
def sar_gcs(capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> Callable[..., Done]:
    """Run the command line in this process (logging left as the test runner set it up)."""
    monkeypatch.setattr(cli, "configure_logging", lambda level: None)

    def run(*args: str) -> Done:
        code = cli.main(list(args))
        out = capsys.readouterr()
        return Done(code, out.out, out.err)

    return run


def test_put_a_caltopo_export_and_read_status(
    served: str, tmp_path: Path, paper_items: list[PutItem], sar_gcs: Callable[..., Done]
) -> None:
    common = ["--connect", served, "--incident", "ops"]
    tile = tmp_path / "terrain.tif"
    tile.write_bytes(paper_items[0].payload)
    export = tmp_path / "export.json"  # what CalTopo exports: a FeatureCollection of assignments
    sectors = [json.loads(i.payload) for i in paper_items if i.kind == "sectors"]
    broken = {**sectors[0], "id": "broken", "geometry": {"type": "Point", "coordinates": [0, 0]}}
    export.write_text(json.dumps({"type": "FeatureCollection", "features": [*sectors, broken]}))
    done = sar_gcs("put", "dem", str(tile), *common)
    assert done.returncode == 0 and "dem terrain: accepted (incident revision 1)" in done.stdout
    done = sar_gcs("put", "sector", str(export), *common)
    assert done.returncode == 1  # one of the three was refused, and said so
    lines = done.stdout.splitlines()
    assert lines[:2] == ["sector A: accepted (incident revision 2)", "sector B: accepted (incident revision 3)"]
    assert lines[2].startswith("sector broken: REFUSED [invalid_geojson]") and "geometry.type" in lines[2]
    done = sar_gcs("request", "status", *common)
    assert done.returncode == 0
    status = json.loads(done.stdout)
    assert [s["sector_id"] for s in status["sectors"]] == ["A", "B"] and status["missing"] == ["lkp", "fleet"]
    done = sar_gcs("put", "sector", "--delete", "B", *common)
    assert done.returncode == 0 and "sector B: deleted" in done.stdout


def test_errors_exit_non_zero_with_the_daemons_message(served: str, sar_gcs: Callable[..., Done]) -> None:
    done = sar_gcs("request", "plan", "--connect", served, "--incident", "ops")
    assert done.returncode == 2 and "[not_ready]" in done.stderr
    done = sar_gcs("request", "status", "--connect", served, "--incident", "nobody")
    assert done.returncode == 2 and "[unknown_incident]" in done.stderr


def test_put_and_delete_the_wind(served: str, tmp_path: Path, sar_gcs: Callable[..., Done]) -> None:
    common = ["--connect", served, "--incident", "ops"]
    wind = tmp_path / "wind.json"
    wind.write_text('{"speed_m_s": 6.0, "from_deg": 270.0}')
    done = sar_gcs("put", "wind", str(wind), *common)
    assert done.returncode == 0 and done.stdout.startswith("wind wind: accepted (incident revision ")
    status = json.loads(sar_gcs("request", "status", *common).stdout)
    assert (status["wind"]["speed_m_s"], status["wind"]["from_deg"], status["wind"]["source"]) == (6.0, 270.0, "put")
    wind.write_text('{"speed_m_s": -6.0, "from_deg": 270.0}')
    done = sar_gcs("put", "wind", str(wind), *common)
    assert done.returncode == 1 and "wind wind: REFUSED [invalid_value]" in done.stdout and "speed_m_s" in done.stdout
    done = sar_gcs("put", "wind", "--delete", "wind", *common)
    assert done.returncode == 0 and "wind wind: deleted" in done.stdout
    assert json.loads(sar_gcs("request", "status", *common).stdout)["wind"]["source"] == "config"
