"""Durable incident state: one SQLite file per daemon (``<data_dir>/state.sqlite3``).

Every accepted input and every plan is committed here before it is acknowledged. The database runs in
WAL mode with ``synchronous=FULL``: a commit has reached the disk when the call returns, so a daemon
killed with SIGKILL (or a power cut) right after an acknowledgement still has the input on restart.
Each write is one transaction, so a failure leaves nothing half-written. A lock file keeps two daemons
from sharing one data directory.

The connection is shared by the event loop and worker threads behind one lock; every call is short.
"""

from __future__ import annotations

import fcntl
import io
import json
import logging
import os
import sqlite3
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from gcs.errors import GcsError
from planner.grid import GridSpec
from planner.terrain import Terrain

logger = logging.getLogger(__name__)

SCHEMA_VERSION = "1"
_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS revisions (incident TEXT PRIMARY KEY, revision INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS inputs (
    incident TEXT NOT NULL, kind TEXT NOT NULL, item_id TEXT NOT NULL,
    payload BLOB NOT NULL, revision INTEGER NOT NULL, updated_utc TEXT NOT NULL,
    PRIMARY KEY (incident, kind, item_id));
CREATE TABLE IF NOT EXISTS plans (
    plan_id TEXT PRIMARY KEY, incident TEXT NOT NULL, created_utc TEXT NOT NULL, revision INTEGER NOT NULL,
    request TEXT NOT NULL, summary TEXT NOT NULL, document TEXT NOT NULL, terrain BLOB);
CREATE INDEX IF NOT EXISTS plans_by_incident ON plans (incident, created_utc);
CREATE TABLE IF NOT EXISTS uploads (
    seq INTEGER PRIMARY KEY AUTOINCREMENT, incident TEXT NOT NULL, plan_id TEXT NOT NULL,
    uav_id TEXT NOT NULL, at_utc TEXT NOT NULL, ok INTEGER NOT NULL, result TEXT NOT NULL);
"""


class StoreError(GcsError):
    """The data directory cannot be used (locked by another daemon, unwritable, wrong schema)."""


def utc_now() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


@dataclass(frozen=True, slots=True)
class StoredInput:
    incident: str
    kind: str
    item_id: str
    payload: bytes
    revision: int
    updated_utc: str


@dataclass(frozen=True, slots=True)
class StoredPlan:
    """A plan as persisted; ``document`` is the ``plan.geojson`` mapping (with ``properties.plan_id``)."""

    plan_id: str
    incident: str
    created_utc: str
    revision: int
    request: dict[str, Any]
    summary: dict[str, Any]


@dataclass(frozen=True, slots=True)
class StoredUpload:
    incident: str
    plan_id: str
    uav_id: str
    at_utc: str
    ok: bool
    result: dict[str, Any]


class Store:
    """The daemon's SQLite state. Open with :meth:`open`; close with :meth:`close`."""

    def __init__(self, path: Path, lock_fd: int, conn: sqlite3.Connection) -> None:
        self.path = path
        self._lock_fd = lock_fd
        self._conn = conn
        self._mutex = threading.Lock()

    @classmethod
    def open(cls, data_dir: Path | str) -> Store:
        directory = Path(data_dir)
        try:
            directory.mkdir(parents=True, exist_ok=True)
            lock_fd = os.open(directory / "lock", os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as err:
            raise StoreError(f"cannot use data directory {str(directory)!r}: {err}") from None
        try:
            fcntl.flock(lock_fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(lock_fd)
            raise StoreError(f"data directory {str(directory)!r} is in use by another sar-gcs daemon") from None
        path = directory / "state.sqlite3"
        conn = sqlite3.connect(path, check_same_thread=False, isolation_level=None)
        conn.execute("PRAGMA journal_mode=WAL")
        conn.execute("PRAGMA synchronous=FULL")
        conn.executescript(_SCHEMA)
        store = cls(path, lock_fd, conn)
        store._check_schema()
        logger.info("state in %s", path)
        return store

    def close(self) -> None:
        with self._mutex:
            self._conn.close()
        fcntl.flock(self._lock_fd, fcntl.LOCK_UN)
        os.close(self._lock_fd)

    def _check_schema(self) -> None:
        with self._transaction() as cur:
            row = cur.execute("SELECT value FROM meta WHERE key = 'schema_version'").fetchone()
            if row is None:
                cur.execute("INSERT INTO meta VALUES ('schema_version', ?)", (SCHEMA_VERSION,))
            elif row[0] != SCHEMA_VERSION:
                raise StoreError(f"{self.path}: schema version {row[0]}, this daemon needs {SCHEMA_VERSION}")

    @contextmanager
    def _transaction(self) -> Iterator[sqlite3.Cursor]:
        with self._mutex:
            cur = self._conn.cursor()
            cur.execute("BEGIN IMMEDIATE")
            try:
                yield cur
            except BaseException:
                cur.execute("ROLLBACK")
                raise
            cur.execute("COMMIT")

    def _bump(self, cur: sqlite3.Cursor, incident: str) -> int:
        cur.execute(
            "INSERT INTO revisions VALUES (?, 1) ON CONFLICT(incident) DO UPDATE SET revision = revision + 1",
            (incident,),
        )
        return int(cur.execute("SELECT revision FROM revisions WHERE incident = ?", (incident,)).fetchone()[0])

    # --- inputs -------------------------------------------------------------------------------------------
    def put_input(self, incident: str, kind: str, item_id: str, payload: bytes) -> StoredInput:
        """Insert or replace one input; returns it with the incident's new revision. Durable on return."""
        now = utc_now()
        with self._transaction() as cur:
            revision = self._bump(cur, incident)
            cur.execute(
                "INSERT OR REPLACE INTO inputs VALUES (?, ?, ?, ?, ?, ?)",
                (incident, kind, item_id, payload, revision, now),
            )
        return StoredInput(incident, kind, item_id, payload, revision, now)

    def delete_input(self, incident: str, kind: str, item_id: str) -> int | None:
        """Remove one input; the new revision, or ``None`` when there was nothing to remove."""
        with self._transaction() as cur:
            cur.execute("DELETE FROM inputs WHERE incident = ? AND kind = ? AND item_id = ?", (incident, kind, item_id))
            if cur.rowcount == 0:
                return None
            return self._bump(cur, incident)

    def inputs(self, incident: str) -> list[StoredInput]:
        with self._mutex:
            rows = self._conn.execute(
                "SELECT incident, kind, item_id, payload, revision, updated_utc FROM inputs WHERE incident = ? "
                "ORDER BY kind, item_id",
                (incident,),
            ).fetchall()
        return [StoredInput(r[0], r[1], r[2], bytes(r[3]), int(r[4]), r[5]) for r in rows]

    def payload(self, incident: str, kind: str, item_id: str) -> bytes | None:
        with self._mutex:
            row = self._conn.execute(
                "SELECT payload FROM inputs WHERE incident = ? AND kind = ? AND item_id = ?", (incident, kind, item_id)
            ).fetchone()
        return None if row is None else bytes(row[0])

    def revision(self, incident: str) -> int:
        with self._mutex:
            row = self._conn.execute("SELECT revision FROM revisions WHERE incident = ?", (incident,)).fetchone()
        return 0 if row is None else int(row[0])

    # --- plans --------------------------------------------------------------------------------------------
    def put_plan(self, plan: StoredPlan, document: dict[str, Any], terrain: Terrain | None) -> None:
        """Persist a plan with its document and the terrain it was planned over. Durable on return."""
        blob = _terrain_blob(terrain) if terrain is not None else None
        with self._transaction() as cur:
            cur.execute(
                "INSERT INTO plans VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    plan.plan_id,
                    plan.incident,
                    plan.created_utc,
                    plan.revision,
                    json.dumps(plan.request),
                    json.dumps(plan.summary),
                    json.dumps(document, allow_nan=False),
                    blob,
                ),
            )

    def plans(self, incident: str) -> list[StoredPlan]:
        with self._mutex:
            rows = self._conn.execute(
                "SELECT plan_id, incident, created_utc, revision, request, summary FROM plans WHERE incident = ? "
                "ORDER BY created_utc, plan_id",
                (incident,),
            ).fetchall()
        return [StoredPlan(r[0], r[1], r[2], int(r[3]), json.loads(r[4]), json.loads(r[5])) for r in rows]

    def plan_document(self, plan_id: str) -> dict[str, Any] | None:
        with self._mutex:
            row = self._conn.execute("SELECT document FROM plans WHERE plan_id = ?", (plan_id,)).fetchone()
        return None if row is None else dict(json.loads(row[0]))

    def plan_terrain(self, plan_id: str) -> Terrain | None:
        with self._mutex:
            row = self._conn.execute("SELECT terrain FROM plans WHERE plan_id = ?", (plan_id,)).fetchone()
        return None if row is None or row[0] is None else _terrain_from_blob(bytes(row[0]))

    # --- uploads ------------------------------------------------------------------------------------------
    def put_uploads(self, records: list[StoredUpload]) -> None:
        with self._transaction() as cur:
            cur.executemany(
                "INSERT INTO uploads (incident, plan_id, uav_id, at_utc, ok, result) VALUES (?, ?, ?, ?, ?, ?)",
                [(r.incident, r.plan_id, r.uav_id, r.at_utc, int(r.ok), json.dumps(r.result)) for r in records],
            )

    def last_uploads(self, incident: str) -> list[StoredUpload]:
        """The latest upload record per vehicle of ``incident``."""
        with self._mutex:
            rows = self._conn.execute(
                "SELECT incident, plan_id, uav_id, at_utc, ok, result FROM uploads WHERE seq IN "
                "(SELECT MAX(seq) FROM uploads WHERE incident = ? GROUP BY uav_id) ORDER BY uav_id",
                (incident,),
            ).fetchall()
        return [StoredUpload(r[0], r[1], r[2], r[3], bool(r[4]), json.loads(r[5])) for r in rows]


def _terrain_blob(terrain: Terrain) -> bytes:
    g = terrain.grid
    buf = io.BytesIO()
    np.savez_compressed(
        buf,
        elevation_amsl_m=terrain.elevation_amsl_m,
        grid=np.array([g.x0_m, g.y0_m, g.resolution_m, g.n_x, g.n_y], dtype=np.float64),
        vertical_datum=np.array(terrain.vertical_datum),
    )
    return buf.getvalue()


def _terrain_from_blob(blob: bytes) -> Terrain:
    with np.load(io.BytesIO(blob)) as z:
        x0, y0, res, n_x, n_y = (float(v) for v in z["grid"])
        grid = GridSpec(x0, y0, res, int(n_x), int(n_y))
        return Terrain(grid, np.array(z["elevation_amsl_m"]), vertical_datum=str(z["vertical_datum"]))
