"""``[http]`` validation, the operator role read from the Zenoh ACL, HTTP Basic checks, the missing-library page."""

from __future__ import annotations

import base64
from pathlib import Path

import pytest
import zenoh

from gcs.config.load import load_config
from gcs.errors import ConfigError
from gcs.web.app import VENDOR_FILES, missing_vendor_files
from gcs.web.auth import Operators, acl_operators, load_operators, read_credentials
from tests.web.conftest import ZENOH_DIR, Served, http, serve


def basic(user: str, password: str) -> str:
    return "Basic " + base64.b64encode(f"{user}:{password}".encode()).decode()


def http_config(**table: object) -> object:
    return load_config(overrides={"http": table}).http


def test_listen_is_parsed_and_bad_values_are_named() -> None:
    assert http_config().listen is None  # off by default
    h = http_config(listen="127.0.0.1:8080")
    assert h.listen == ("127.0.0.1", 8080) and h.url == "http://127.0.0.1:8080"
    assert http_config(listen="[::1]:9000").listen == ("::1", 9000)
    for bad in ("8080", "localhost:", ":8080", "host:eighty", "127.0.0.1:70000"):
        with pytest.raises(ConfigError, match="http.listen"):
            http_config(listen=bad)
    with pytest.raises(ConfigError, match="http.vehicles_interval_s"):
        http_config(vehicles_interval_s=0)


def test_open_buttons_are_refused_beyond_loopback() -> None:
    assert http_config(listen="localhost:8080", allow_unauthenticated_operator=True).allow_unauthenticated_operator
    with pytest.raises(ConfigError, match="allow_unauthenticated_operator.*loopback"):
        http_config(listen="0.0.0.0:8080", allow_unauthenticated_operator=True)


def test_operators_are_the_users_the_acl_lets_upload(tmp_path: Path) -> None:
    config = zenoh.Config.from_file(str(ZENOH_DIR / "command-post.json5"))
    users = set(read_credentials(ZENOH_DIR / "credentials.example.txt"))
    assert users == {"operator", "viewer", "daemon-1", "daemon-2"}
    assert acl_operators(config, users) == {"operator", "daemon-1", "daemon-2"}  # not the viewer
    # with access control off, every user may upload (as every Zenoh session may)
    assert acl_operators(zenoh.Config.from_json5("{}"), users) == users
    narrowed = zenoh.Config.from_json5(
        '{access_control: {enabled: true, default_permission: "deny", rules: [{id: "u", permission: "allow", '
        'flows: ["ingress"], messages: ["query"], key_exprs: ["sar/alpha/upload"]}], '
        'subjects: [{id: "s", usernames: ["viewer"]}], policies: [{rules: ["u"], subjects: ["s"]}]}}'
    )
    assert acl_operators(narrowed, users) == set()  # one incident's upload only does not make an operator of all


def test_basic_auth_checks_password_and_role() -> None:
    ops = Operators({"operator": "pw", "viewer": "vw"}, frozenset({"operator"}), False, "test")
    assert ops.check(basic("operator", "pw")) == (True, "operator")
    assert not ops.check(basic("operator", "nope"))[0]
    assert "not an operator" in ops.check(basic("viewer", "vw"))[1]
    assert not ops.check(None)[0] and not ops.check("Basic !!!")[0] and not ops.check("Bearer x")[0]
    nobody = Operators({}, frozenset(), False, "none")
    assert "no operator credentials" in nobody.check(basic("operator", "pw"))[1]
    assert Operators({}, frozenset(), True, "none").check(None)[0]


def test_credentials_come_from_http_or_the_zenoh_config(tmp_path: Path) -> None:
    app = load_config(overrides={"zenoh": {"config_file": str(ZENOH_DIR / "command-post.json5")}})
    ops = load_operators(app.http, app.zenoh)  # the dictionary named by the Zenoh file (relative to the cwd)
    assert ops.operators == {"operator", "daemon-1", "daemon-2"} and not ops.open_
    own = tmp_path / "users.txt"
    own.write_text("alice:secret\n\nbob:pw\n")
    app = load_config(overrides={"http": {"credentials_file": str(own)}})
    assert load_operators(app.http, app.zenoh).operators == {"alice", "bob"}  # no ACL: everyone
    own.write_text("no colon here\n")
    with pytest.raises(ConfigError, match="users.txt:1: expected user:password"):
        load_operators(app.http, app.zenoh)


def test_without_credentials_the_buttons_are_refused(tmp_path: Path) -> None:
    s: Served = serve(tmp_path / "data")
    try:
        status, _, body = http(f"{s.url}/api/alpha/plan", "POST", {})
        assert status == 403 and b"no operator credentials" in body
        assert s.daemon.incidents.plans["alpha"] == []
    finally:
        s.running.stop()


def test_a_missing_map_library_is_a_clear_500(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert missing_vendor_files() == []  # make vendor ran (make test runs it)
    assert missing_vendor_files(tmp_path) == list(VENDOR_FILES)
    import gcs.web.app as web_app

    monkeypatch.setattr(web_app, "STATIC_DIR", tmp_path)
    s: Served = serve(tmp_path / "data")
    try:
        status, _, body = http(s.url + "/")
        assert status == 500 and b"make vendor" in body and b"leaflet.js" in body
    finally:
        s.running.stop()
