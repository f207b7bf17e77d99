"""A fit's natural key (material, model, metric, bands, options hash): saving the same fit twice
changes nothing, so a retried task or a second batch never duplicates one."""

from __future__ import annotations

import json
import sqlite3

import numpy as np
import pytest

from brdfdb.errors import StoreError
from brdfdb.records import FitRecord
from brdfdb.records.fit import options_hash
from brdfdb.store import Store
from brdfdb.store.schema import MIGRATIONS, NATURAL_KEY_VERSION, _apply
from tests.conftest import make_measurement, store_state

RECORD = {"model": "lambert1760:default", "metric": "l2", "material": "a", "error": 0.25, "seed": 0,
          "optimizer": "direct+bobyqa", "weighting": "uniform", "max_theta_deg": 80.0, "noise_option": "auto",
          "wall_time_s": 1.5}


@pytest.fixture
def store(tmp_path):
    with Store(tmp_path / "s.sqlite") as s:
        s.ingest(make_measurement(name="a"))
        yield s


def test_the_same_record_saved_twice_is_a_no_op(store) -> None:
    first = store.save_fit("a", RECORD, {"trace": np.arange(4.0)})
    before = store_state(store.path)
    assert store.save_fit("a", RECORD, {"trace": np.arange(4.0)}) == first
    assert store_state(store.path) == before


def test_keep_same_keeps_the_first_save_of_a_natural_key(store) -> None:
    first = store.save_fit("a", RECORD, {})
    before = store_state(store.path)
    again = dict(RECORD, wall_time_s=2.5, error=0.2500001)  # the same fit, run again (a retried task)
    assert store.save_fit("a", again, {}, keep_same=True) == first
    assert store_state(store.path) == before
    assert store.fits("a")[0].wall_time_s == 1.5


def test_other_options_are_another_fit_in_the_same_slot(store) -> None:
    store.save_fit("a", RECORD, {})
    other = dict(RECORD, seed=7)
    assert options_hash(other) != options_hash(RECORD)
    with pytest.raises(StoreError, match="has a lambert1760:default fit already"):
        store.save_fit("a", other, {}, replace=False, keep_same=True)
    new = store.save_fit("a", other, {}, keep_same=True)  # replace (the default): the newer run
    assert [f.id for f in store.fits("a")] == [new] and store.fits("a")[0].seed == 7


def test_without_keep_same_a_refit_replaces(store) -> None:
    store.save_fit("a", RECORD, {})
    new = store.save_fit("a", dict(RECORD, wall_time_s=9.0), {})
    assert [(f.id, f.wall_time_s) for f in store.fits("a")] == [(new, 9.0)]


def test_the_hash_reads_only_the_options() -> None:
    assert options_hash(dict(RECORD, error=9.0, wall_time_s=0.0, params={"kd": [1]})) == options_hash(RECORD)
    for key, value in (("noise_option", "additive"), ("max_theta_deg", 70.0), ("optimizer", "crs2+cobyla"),
                       ("bands_option", "550"), ("mcmc", {"walkers": 8})):
        assert options_hash(dict(RECORD, **{key: value})) != options_hash(RECORD), key
    assert FitRecord.from_json(RECORD).options_hash == options_hash(FitRecord.from_json(RECORD).to_json())


def test_migration_fills_the_hash_of_stored_fits(tmp_path) -> None:
    path = tmp_path / "v6.sqlite"
    with Store(path) as s:
        s.ingest(make_measurement(name="a"))
        s.save_fit("a", RECORD, {})
    conn = sqlite3.connect(path)  # back to v6: no options_hash column
    conn.execute("ALTER TABLE fits DROP COLUMN options_hash")
    conn.execute(f"PRAGMA user_version = {NATURAL_KEY_VERSION - 1}")
    conn.commit()
    conn.close()
    with Store(path) as s:
        stored = s.fits("a")[0]
        assert s.save_fit("a", dict(RECORD, wall_time_s=3.0), {}, keep_same=True) == stored.id
    conn = sqlite3.connect(path)
    text, h = conn.execute("SELECT record, options_hash FROM fits").fetchone()
    conn.close()
    assert h == options_hash(json.loads(text))


def test_migration_is_one_step_on_top_of_v6() -> None:
    conn = sqlite3.connect(":memory:")
    for step in MIGRATIONS[:NATURAL_KEY_VERSION]:
        _apply(conn, step)
    assert "options_hash" in {r[1] for r in conn.execute("PRAGMA table_info(fits)")}
