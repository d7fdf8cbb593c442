"""The SQLite store: revisions, plans, uploads, the data-directory lock, and all-or-nothing writes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gcs.service.store import Store, StoredPlan, StoredUpload, StoreError
from planner.grid import GridSpec
from planner.terrain import Terrain


def test_inputs_survive_reopening_with_increasing_revisions(tmp_path: Path) -> None:
    store = Store.open(tmp_path)
    a = store.put_input("inc", "sectors", "A", b"one")
    b = store.put_input("inc", "sectors", "A", b"two")
    store.put_input("other", "lkp", "lkp", b"x")
    assert (a.revision, b.revision) == (1, 2)
    assert store.delete_input("inc", "sectors", "missing") is None
    store.put_input("inc", "dem", "t", b"tile")
    assert store.delete_input("inc", "dem", "t") == 4
    store.close()
    again = Store.open(tmp_path)
    assert [(i.kind, i.item_id, i.payload) for i in again.inputs("inc")] == [("sectors", "A", b"two")]
    assert again.revision("inc") == 4 and again.revision("other") == 1 and again.revision("none") == 0
    again.close()


def test_a_data_directory_serves_one_daemon_at_a_time(tmp_path: Path) -> None:
    store = Store.open(tmp_path)
    with pytest.raises(StoreError, match="in use by another"):
        Store.open(tmp_path)
    store.close()
    Store.open(tmp_path).close()


def test_plans_keep_document_and_terrain(tmp_path: Path) -> None:
    store = Store.open(tmp_path)
    terrain = Terrain(GridSpec(0, 0, 10, 3, 2), np.arange(6.0).reshape(2, 3) + 500, vertical_datum="EGM96")
    plan = StoredPlan("p1", "inc", "2026-01-01T00:00:00.000Z", 7, {"seed": 1}, {"risk_pct_of_no_uav": 40.0})
    store.put_plan(plan, {"type": "FeatureCollection", "features": []}, terrain)
    assert store.plans("inc") == [plan] and store.plans("other") == []
    assert store.plan_document("p1") == {"type": "FeatureCollection", "features": []}
    back = store.plan_terrain("p1")
    assert back is not None and back.grid == terrain.grid and back.vertical_datum == "EGM96"
    np.testing.assert_array_equal(back.elevation_amsl_m, terrain.elevation_amsl_m)
    assert store.plan_document("nope") is None
    store.close()


def test_a_failed_write_stores_nothing(tmp_path: Path) -> None:
    store = Store.open(tmp_path)
    plan = StoredPlan("p1", "inc", "t", 1, {}, {})
    with pytest.raises(ValueError):
        store.put_plan(plan, {"bad": float("nan")}, None)  # NaN is not JSON: the transaction is rolled back
    assert store.plans("inc") == []
    store.put_plan(plan, {"ok": 1}, None)  # the same id is free: nothing half-written was left behind
    with pytest.raises(Exception, match="UNIQUE"):
        store.put_plan(plan, {"ok": 2}, None)
    assert store.plan_document("p1") == {"ok": 1}
    store.close()


def test_last_upload_per_vehicle(tmp_path: Path) -> None:
    store = Store.open(tmp_path)
    store.put_uploads(
        [
            StoredUpload("inc", "p1", "uav1", "t1", False, {"message": "timeout"}),
            StoredUpload("inc", "p1", "uav2", "t1", True, {}),
        ]
    )
    store.put_uploads([StoredUpload("inc", "p2", "uav1", "t2", True, {"message": "ok"})])
    last = {u.uav_id: (u.plan_id, u.ok) for u in store.last_uploads("inc")}
    assert last == {"uav1": ("p2", True), "uav2": ("p1", True)}
    store.close()
