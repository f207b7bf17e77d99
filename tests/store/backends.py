"""Both store backends for the tests: a throw-away PostgreSQL server per session, a fresh
database per test, and raw SQL on either backend (what the store holds, not what it says).

The server: $BRDFDB_TEST_POSTGRES (a URL of a database on a server where the tests may create
databases), else a cluster started here (:class:`brdfdb.store.pg_cluster.LocalCluster`) and
removed at the end. Without either, the PostgreSQL half is skipped with its reason (a failure
under CI, which installs the server).
"""

from __future__ import annotations

import itertools
import os
import sqlite3
import urllib.parse
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from brdfdb.store.pg_cluster import ClusterUnavailableError, LocalCluster
from brdfdb.store.urls import is_url

SERVER_ENV = "BRDFDB_TEST_POSTGRES"
BACKENDS = ("sqlite", "postgresql")

_names = itertools.count(1)


class ExternalServer:
    """A server the tests were given: databases made on it and dropped at the end."""

    def __init__(self, url: str) -> None:
        self.admin_url, self.made = url, []

    def create_database(self, name: str) -> str:
        import psycopg

        with psycopg.connect(self.admin_url, autocommit=True) as conn:
            conn.execute(f'DROP DATABASE IF EXISTS "{name}"')
            conn.execute(f'CREATE DATABASE "{name}"')
        self.made.append(name)
        parts = urllib.parse.urlsplit(self.admin_url)
        return f"{parts.scheme}://{parts.netloc}/{name}" + (f"?{parts.query}" if parts.query else "")

    def remove(self) -> None:
        import psycopg

        with psycopg.connect(self.admin_url, autocommit=True) as conn:
            for name in self.made:
                conn.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


def unavailable(reason: str) -> None:
    message = f"PostgreSQL half skipped: {reason}"
    if os.environ.get("CI"):  # CI installs the server: its absence is a failure there
        pytest.fail(message)
    pytest.skip(message)


@pytest.fixture(scope="session")
def pg_server() -> Iterator[LocalCluster | ExternalServer]:
    """The session's PostgreSQL server (see the module's docstring)."""
    given = os.environ.get(SERVER_ENV)
    if given:
        server: LocalCluster | ExternalServer = ExternalServer(given)
    else:
        try:
            server = LocalCluster(fsync=False)  # a throw-away cluster: durability is not under test
        except ClusterUnavailableError as exc:
            unavailable(str(exc))
    yield server
    server.remove()


@pytest.fixture
def pg_cluster(pg_server) -> LocalCluster:
    """The session's server, which the test may stop and start (not one it was given)."""
    if not isinstance(pg_server, LocalCluster):
        pytest.skip(f"needs a server the tests started (stops and restarts it); ${SERVER_ENV} gave one")
    return pg_server


def new_database(server: LocalCluster | ExternalServer) -> str:
    return server.create_database(f"brdfdb_test_{os.getpid()}_{next(_names)}")


@pytest.fixture
def pg_url(pg_server) -> str:
    """A fresh, empty PostgreSQL database's URL."""
    return new_database(pg_server)


@pytest.fixture(params=BACKENDS)
def store_location(request, tmp_path) -> Path | str:
    """Where a new store goes, once per backend: an SQLite file's path or a fresh database's URL."""
    if request.param == "sqlite":
        return tmp_path / "s.sqlite"
    return new_database(request.getfixturevalue("pg_server"))


def location_of(store: Any) -> Path | str:
    """What a store was opened from (a URL keeps its password: the tests' servers have none)."""
    return getattr(store, "url", None) or store.path


def sql(where: Any, query: str, params: tuple = ()) -> list[tuple]:
    """Rows of a raw query on a store's file or database (``?`` placeholders on both)."""
    where = location_of(where) if not isinstance(where, str | Path) else where
    if is_url(where):
        import psycopg

        with psycopg.connect(str(where)) as conn:
            return [tuple(r) for r in conn.execute(query.replace("?", "%s"), params or None).fetchall()]
    conn = sqlite3.connect(where)
    try:
        return conn.execute(query, params).fetchall()
    finally:
        conn.close()


def pg_state(url: str) -> list:
    """Every row of every table of a database (what ``store_state`` is for a file)."""
    tables = [r[0] for r in sql(url, "SELECT table_name FROM information_schema.tables"
                                     " WHERE table_schema = current_schema() ORDER BY table_name")]
    return [(t, sorted(sql(url, f"SELECT * FROM {t}"))) for t in tables]
