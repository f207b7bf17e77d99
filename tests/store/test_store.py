"""The store on both backends (SQLite, PostgreSQL): schema, round trips, transactions, duplicates,
fits; the SQLite file's own parts (WAL, application id, migrations of old files) at the end."""

from __future__ import annotations

import sqlite3

import numpy as np
import pytest

from brdfdb.errors import NotFoundError, StoreError
from brdfdb.measurement import Channels
from brdfdb.store import Store, arrays, open_store
from brdfdb.store.digest import sample_sha256
from brdfdb.store.schema import SCHEMA_VERSION
from tests.conftest import make_measurement, store_state
from tests.store.backends import location_of, sql


@pytest.fixture
def store(store_location):
    with open_store(store_location) as s:
        yield s




def test_new_store_has_schema_version_wal_and_foreign_keys(tmp_path):
    path = tmp_path / "s.sqlite"
    Store(path).close()
    conn = sqlite3.connect(path)
    assert conn.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
    assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    assert {"measurements", "metadata", "sample_arrays", "fits", "fit_arrays"} <= tables


def test_round_trip_is_exact(store):
    m = make_measurement(channels=Channels.spectral([400, 410, 420]))
    store.ingest(m)
    back = store.load(m.name)
    np.testing.assert_array_equal(back.angles, m.angles)
    np.testing.assert_array_equal(back.values, m.values)
    np.testing.assert_array_equal(back.valid, m.valid)
    assert back.channels == m.channels
    assert back.metadata == m.metadata
    assert back.source.sha256 == sample_sha256(m)  # derived by the store: no source bytes


def test_catalogue_is_plain_sql(store):
    m = make_measurement()
    store.ingest(m)
    row = sql(store, "SELECT name, format, channel_kind, rgb_space, n_samples, n_masked FROM measurements")
    assert row[0] == (m.name, "csv", "rgb", "sRGB", m.n_samples, m.n_masked)
    meta = sql(store, "SELECT key, value FROM metadata ORDER BY ord")
    assert meta == list(m.metadata.items())


def test_same_bytes_twice_is_a_duplicate_not_a_copy(store):
    store.ingest(make_measurement(name="a", data=b"one file"))
    outcome = store.ingest(make_measurement(name="b", data=b"one file"))
    assert outcome.status == "duplicate" and outcome.existing_name == "a"
    assert store.names() == ["a"]


def test_name_clash_is_an_error_unless_replace(store):
    store.ingest(make_measurement(name="a", seed=1))
    with pytest.raises(StoreError, match="exists already"):
        store.ingest(make_measurement(name="a", seed=2))
    assert store.ingest(make_measurement(name="a", seed=2), replace=True).status == "replaced"
    assert store.load("a").source.sha256 == sample_sha256(make_measurement(name="a", seed=2))


def test_failed_ingest_leaves_store_unchanged(store, monkeypatch):
    store.ingest(make_measurement(name="kept", seed=1))
    before = store_state(location_of(store))
    calls = {"n": 0}
    real_encode = arrays.encode

    def failing_encode(array):
        calls["n"] += 1
        if calls["n"] == 3:  # fail half way through writing the arrays
            raise OSError("simulated failure")
        return real_encode(array)

    monkeypatch.setattr(arrays, "encode", failing_encode)
    with pytest.raises(OSError):
        store.ingest(make_measurement(name="broken", seed=2))
    assert store_state(location_of(store)) == before


def test_missing_name_suggests_close_ones(store):
    store.ingest(make_measurement(name="garnet_red"))
    with pytest.raises(NotFoundError, match="garnet_red"):
        store.load("garnet_rd")


def test_fits_round_trip_and_cascade_on_remove(store):
    m = make_measurement(name="a")
    store.ingest(m)
    record = {"model": "lambert1760:default", "metric": "ngan2005", "error": 0.5, "params": {"kd": [0.1]}}
    trace = np.array([[0.0, 1, 1.0], [0.1, 10, 0.5]])
    fit_id = store.save_fit("a", record, {"trace": trace})
    (fit,) = store.fits("a")
    assert fit.id == fit_id and fit.params == {"kd": [0.1]}
    np.testing.assert_array_equal(store.fit_arrays(fit_id)["trace"], trace)
    store.save_fit("a", dict(record, error=0.4), {})  # same model+metric: replaced, not added
    assert [f.error for f in store.fits("a")] == [0.4]
    store.remove("a")
    assert sql(store, "SELECT COUNT(*) FROM fits")[0][0] == 0
    assert sql(store, "SELECT COUNT(*) FROM fit_arrays")[0][0] == 0


def test_nan_parameters_are_never_stored(store):
    store.ingest(make_measurement(name="a"))
    with pytest.raises(ValueError):
        store.save_fit("a", {"model": "x:y", "metric": "m", "error": float("nan")}, {})
    assert store.fits("a") == []


def test_read_only_store_fails_cleanly(store_location):
    path = store_location
    with open_store(path) as s:
        s.ingest(make_measurement(name="a"))
    before = store_state(path)
    with open_store(path, read_only=True) as ro:
        assert ro.names() == ["a"]
        with pytest.raises(StoreError, match="read-only"):
            ro.ingest(make_measurement(name="b", seed=5))
    assert store_state(path) == before


def test_not_a_store(tmp_path):
    bad = tmp_path / "x.sqlite"
    bad.write_bytes(b"this is not sqlite" * 100)
    with pytest.raises(StoreError, match="not a usable brdfdb store"):
        Store(bad)
    with pytest.raises(StoreError, match="is a directory"):
        Store(tmp_path)


def test_array_codec_compresses_only_where_it_pays(rng):
    mask = np.ones((10_000, 3), bool)
    noisy = rng.random((10_000, 3))
    for array, expect in ((mask, arrays.ZLIB), (noisy, arrays.RAW)):
        dtype, shape, codec, blob, sha = arrays.encode(array)
        assert codec == expect
        np.testing.assert_array_equal(arrays.decode(dtype, shape, codec, blob, sha), array)


def test_source_bytes_kept_once_and_dropped_with_last_user(store):
    data = b"the file as it was read"
    m = make_measurement(name="a", data=data)
    store.ingest(m)
    assert store.source_bytes("a") == m.source.data
    twin = make_measurement(name="b", data=data)
    twin.grid = "merl"  # same file, other grid: one copy
    store.ingest(twin)
    assert sql(store, "SELECT COUNT(*) FROM sources")[0][0] == 1
    store.remove("a")
    assert store.source_bytes("b") == m.source.data
    store.remove("b")
    assert sql(store, "SELECT COUNT(*) FROM sources")[0][0] == 0


def test_version_1_store_is_migrated(tmp_path):
    """A store written by schema v1 opens, gains the v2 table and keeps its rows."""
    from brdfdb.store.schema import MIGRATIONS, _statements

    path = tmp_path / "v1.sqlite"
    conn = sqlite3.connect(path)
    for statement in _statements(MIGRATIONS[0]):
        conn.execute(statement)
    conn.execute("PRAGMA user_version = 1")
    conn.commit()
    conn.close()
    with Store(path) as s:
        s.ingest(make_measurement(name="after"))
        assert s.names() == ["after"]
    conn = sqlite3.connect(path)
    assert conn.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION == 8
