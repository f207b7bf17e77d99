"""The PostgreSQL backend's own parts: the version row, recognition, migrations, the write lock,
passwords kept out of messages, one-line connection errors."""

from __future__ import annotations

import threading
import time

import pytest

from brdfdb.errors import StoreError
from brdfdb.store import Store, open_store, schema
from brdfdb.store.postgres import PostgresStore, ddl
from tests.conftest import make_measurement, store_state
from tests.store.backends import sql


def test_new_database_gets_the_schema_and_its_version_row(pg_url):
    with Store(pg_url) as s:  # Store(URL) is the PostgreSQL backend, as open_store(URL)
        assert isinstance(s, PostgresStore) and s.version == schema.SCHEMA_VERSION
    version = sql(pg_url, "SELECT version, application FROM brdfdb_schema")
    assert version == [(schema.SCHEMA_VERSION, "brdfdb")]
    types = dict(sql(pg_url, "SELECT table_name || '.' || column_name, data_type"
                             " FROM information_schema.columns WHERE table_schema = current_schema()"))
    assert types["sample_arrays.data"] == "bytea"
    assert types["measurements.theta_i_max_deg"] == "double precision"  # 8 bytes, as SQLite's REAL
    assert types["measurements.id"] == "bigint"
    tables = {t.split(".")[0] for t in types}
    assert set(schema.expected_columns(schema.SCHEMA_VERSION)) | {"brdfdb_schema"} == tables


def test_empty_database_read_only_is_not_a_store_and_stays_empty(pg_url):
    with pytest.raises(StoreError, match="an empty database, not a brdfdb store"):
        open_store(pg_url, read_only=True)
    assert store_state(pg_url) == []


def test_another_programs_database_is_refused_untouched(pg_url):
    sql_do(pg_url, "CREATE TABLE people (name TEXT)", "INSERT INTO people VALUES ('ada')")
    before = store_state(pg_url)
    with pytest.raises(StoreError, match=r"not a brdfdb store: a PostgreSQL database of another program "
                                         r"\(tables people\); nothing was changed"):
        open_store(pg_url)
    assert store_state(pg_url) == before


def test_newer_store_is_refused(pg_url):
    open_store(pg_url).close()
    sql_do(pg_url, f"UPDATE brdfdb_schema SET version = {schema.SCHEMA_VERSION + 1}")
    for read_only in (False, True):
        with pytest.raises(StoreError, match="written by a newer brdfdb"):
            open_store(pg_url, read_only=read_only)


def test_version_1_database_is_migrated(pg_url):
    sql_do(pg_url, "CREATE TABLE brdfdb_schema (version INTEGER NOT NULL, application TEXT NOT NULL)",
           "INSERT INTO brdfdb_schema VALUES (1, 'brdfdb')",
           *[ddl(s) for s in schema._statements(schema.MIGRATIONS[0])])
    with open_store(pg_url) as s:
        assert s.version == schema.SCHEMA_VERSION
        s.ingest(make_measurement(name="after"))
        assert s.names() == ["after"]
    assert sql(pg_url, "SELECT version FROM brdfdb_schema") == [(schema.SCHEMA_VERSION,)]


def test_damaged_schema_is_reported(pg_url):
    open_store(pg_url).close()
    sql_do(pg_url, "ALTER TABLE fit_arrays DROP COLUMN sha256")
    with pytest.raises(StoreError, match=r"the store is damaged: column fit_arrays.sha256 missing"):
        open_store(pg_url)


def test_writers_take_turns_and_readers_do_not_wait(pg_url):
    """A write transaction holds the store's write lock: a second writer waits for its commit
    (as SQLite's BEGIN IMMEDIATE), a reader reads the last committed state meanwhile."""
    with open_store(pg_url) as a, open_store(pg_url) as b, open_store(pg_url, read_only=True) as r:
        a.ingest(make_measurement(name="first"))
        done = threading.Event()
        with a.transaction() as conn:
            conn.execute("UPDATE measurements SET description = 'changing' WHERE name = 'first'")
            writer = threading.Thread(target=lambda: (b.ingest(make_measurement(name="second", seed=2)),
                                                      done.set()))
            writer.start()
            time.sleep(1.0)
            assert not done.is_set()  # waiting for the lock
            assert r.names() == ["first"] and r.summary("first").description == ""
        writer.join(30)
        assert done.is_set() and r.names() == ["first", "second"]


def test_ids_are_never_handed_out_again(pg_url):
    with open_store(pg_url) as s:
        s.ingest(make_measurement(name="a"))
        first = s.summary("a").id
        s.ingest(make_measurement(name="a", seed=2), replace=True)
        s.remove("a")
        s.ingest(make_measurement(name="a", seed=3))
        assert s.summary("a").id == first + 2


def test_store_path_and_errors_never_hold_the_password(pg_cluster, pg_url):
    url = pg_url.replace("postgresql://", "postgresql://root:hunter2@")
    with open_store(url) as s:  # the tests' server trusts local connections: the password is unused
        assert "hunter2" not in str(s.path)
    with pytest.raises(StoreError) as err:
        open_store(url.replace("brdfdb_test_", "missing_"))
    assert "hunter2" not in str(err.value) and str(err.value).startswith("cannot connect to postgresql://root@")


def sql_do(url: str, *statements: str) -> None:
    import psycopg

    with psycopg.connect(url, autocommit=True) as conn:
        for statement in statements:
            conn.execute(statement)
