"""Who may press Plan and Upload: HTTP Basic checked against the Zenoh identities (``docs/web.md``).

The users and passwords are the usrpwd dictionary the daemon's Zenoh session uses (``[zenoh] config_file``'s
``transport/auth/usrpwd/dictionary_file``; or ``[http] credentials_file``): one ``user:password`` per line. The
operators are the users whom that Zenoh config's access control lets query ``sar/<incident>/upload`` (an allow
rule for ingress queries on a key expression that includes it, in a policy naming a subject with the user);
with access control off, every user. Viewing needs no login. With no credentials at all, the buttons are
refused unless ``[http] allow_unauthenticated_operator`` (loopback only).
"""

from __future__ import annotations

import base64
import binascii
import hmac
import json
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import zenoh

from gcs.config.http import HttpConfig
from gcs.config.network import ZenohConfig
from gcs.errors import ConfigError

logger = logging.getLogger(__name__)
PROBE_KEY = "sar/x/upload"  # a concrete upload key: a rule allows upload if its key expressions include it


@dataclass(frozen=True, slots=True)
class Operators:
    """The credentials and the operator role. ``open_``: no credentials and the buttons allowed to anyone."""

    passwords: dict[str, str]
    operators: frozenset[str]
    open_: bool
    source: str

    def check(self, authorization: str | None) -> tuple[bool, str]:
        """``(allowed, why)`` for an ``Authorization`` header value (``None``: none sent)."""
        if self.open_:
            return True, "open (no credentials configured, allow_unauthenticated_operator)"
        if not self.passwords:
            return False, "no operator credentials are configured for the page (see docs/web.md)"
        user, password = _basic(authorization)
        if user is None:
            return False, "operator credentials required (HTTP Basic)"
        known = self.passwords.get(user)
        if known is None or not hmac.compare_digest(known.encode(), (password or "").encode()):
            return False, "wrong user name or password"
        if user not in self.operators:
            return False, f"user {user!r} is not an operator (the Zenoh ACL does not let it upload)"
        return True, user


def _basic(header: str | None) -> tuple[str | None, str | None]:
    if not header or not header.lower().startswith("basic "):
        return None, None
    try:
        text = base64.b64decode(header[6:].strip(), validate=True).decode()
    except (binascii.Error, UnicodeDecodeError):
        return None, None
    user, sep, password = text.partition(":")
    return (user, password) if sep else (None, None)


def read_credentials(path: Path) -> dict[str, str]:
    """A usrpwd dictionary file: ``user:password`` per line (blank lines ignored)."""
    try:
        lines = path.read_text().splitlines()
    except OSError as err:
        raise ConfigError("http.credentials_file", f"cannot read {str(path)!r}: {err}") from None
    out = {}
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        user, sep, password = line.partition(":")
        if not sep or not user:
            raise ConfigError("http.credentials_file", f"{path}:{n}: expected user:password")
        out[user] = password
    return out


def _json(config: zenoh.Config, key: str) -> Any:
    try:
        return json.loads(config.get_json(key))
    except Exception:  # an absent key: zenoh raises
        return None


def acl_operators(config: zenoh.Config, users: set[str]) -> frozenset[str]:
    """The users the config's access control lets query ``sar/*/upload`` (all of ``users`` with it off)."""
    acl = _json(config, "access_control") or {}
    if not acl.get("enabled"):
        return frozenset(users)
    probe = zenoh.KeyExpr(PROBE_KEY)
    upload_rules = {
        r["id"]
        for r in acl.get("rules") or []
        if r.get("permission") == "allow"
        and "query" in (r.get("messages") or [])
        and "ingress" in (r.get("flows") or [])
        and any(zenoh.KeyExpr(k).includes(probe) for k in r.get("key_exprs") or [])
    }
    subjects = {s["id"]: set(s.get("usernames") or []) for s in acl.get("subjects") or []}
    allowed: set[str] = set()
    for policy in acl.get("policies") or []:
        if upload_rules & set(policy.get("rules") or []):
            for subject in policy.get("subjects") or []:
                allowed |= subjects.get(subject, set())
    return frozenset(allowed & users)


def load_operators(http: HttpConfig, zenoh_cfg: ZenohConfig) -> Operators:
    """The page's credentials and operators from the configuration (read once, at startup)."""
    config = zenoh.Config.from_file(zenoh_cfg.config_file) if zenoh_cfg.config_file else None
    dictionary = http.credentials_file
    if not dictionary and config is not None:
        dictionary = _json(config, "transport/auth/usrpwd/dictionary_file") or ""
    if not dictionary:
        return Operators({}, frozenset(), http.allow_unauthenticated_operator, "none")
    passwords = read_credentials(Path(dictionary))
    users = set(passwords)
    operators = acl_operators(config, users) if config is not None else frozenset(users)
    logger.info("web: %d users from %s, operators %s", len(users), dictionary, sorted(operators))
    return Operators(passwords, operators, False, dictionary)
