"""Access control with the shipped example (config/zenoh/command-post.json5): only operators may upload."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from gcs.errors import ConfigError
from gcs.service.client import Client, NoReplyError, PutItem, RequestError
from gcs.service.daemon import Daemon
from gcs.service.embedded import RunningDaemon
from gcs.service.protocol import Code
from tests.integration.conftest import daemon_app, endpoint

ROOT = Path(__file__).resolve().parents[2]
ZENOH_DIR = ROOT / "config" / "zenoh"


@pytest.fixture(scope="module")
def secured(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[RunningDaemon, list[str]]]:
    """A daemon on the shipped ACL example; it records every upload query that reaches it."""
    tmp = tmp_path_factory.mktemp("acl")
    text = (ZENOH_DIR / "command-post.json5").read_text()
    config = tmp / "command-post.json5"  # the same file, with the credentials path made absolute
    config.write_text(text.replace('"config/zenoh/credentials.example.txt"', f'"{ZENOH_DIR}/credentials.example.txt"'))
    app = daemon_app(tmp / "data", ("alpha",), listen=endpoint(), zenoh_config_file=str(config))
    daemon = Daemon(app)
    reached: list[str] = []
    upload = daemon._on_upload

    async def recording(query):  # type: ignore[no-untyped-def]
        reached.append(str(query.key_expr))
        return await upload(query)

    daemon._on_upload = recording  # type: ignore[method-assign]
    with RunningDaemon(daemon) as running:
        yield running, reached


def login(running: RunningDaemon, who: str) -> Client:
    client = Client.open(running.daemon.app.client, "alpha", zenoh_config_file=str(ZENOH_DIR / f"client-{who}.json5"))
    client.wait_for_daemon(5.0)
    return client


def test_an_unauthenticated_session_is_refused(secured: tuple[RunningDaemon, list[str]]) -> None:
    running, _ = secured
    with pytest.raises(ConfigError, match="cannot open the Zenoh session"):
        Client.open(running.daemon.app.client, "alpha")


def test_a_viewer_may_put_and_read_but_never_upload(secured: tuple[RunningDaemon, list[str]]) -> None:
    running, reached = secured
    before = list(reached)
    with login(running, "viewer") as viewer:
        lkp = b'{"type": "Feature", "geometry": {"type": "Point", "coordinates": [8.5, 47.4]}}'
        assert viewer.put_many([PutItem("lkp", "lkp", lkp)])[0]["ok"]
        assert viewer.status()["lkp"]["position"] == [8.5, 47.4]
        for selector in ("sar/alpha/upload", "sar/*/upload", "sar/alpha/**", "sar/**"):
            assert list(viewer.session.get(selector, payload=b'{"plan_id": "latest"}', timeout=2.0)) == []
        with pytest.raises(NoReplyError):
            viewer.upload("latest", timeout_s=2.0)
    assert reached == before  # the daemon never saw a viewer's upload
    assert running.daemon.store.last_uploads("alpha") == []


def test_an_operator_reaches_upload(secured: tuple[RunningDaemon, list[str]]) -> None:
    running, reached = secured
    before = list(reached)
    with login(running, "operator") as operator:
        with pytest.raises(RequestError) as info:
            operator.upload("p-does-not-exist")
    assert info.value.code == Code.UNKNOWN_PLAN  # authorised: the daemon itself answered
    assert reached == [*before, "sar/alpha/upload"]
