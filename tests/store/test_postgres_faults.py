"""Faults under load on a PostgreSQL store: the server stopped and started again under a batch
and inside a transaction; two batches from two processes at once against a sequential run."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from brdfdb.errors import StoreError
from brdfdb.store import open_store
from tests.conftest import make_measurement, store_state
from tests.store.backends import new_database, sql

BRDFDB = [str(Path(sys.executable).with_name("brdfdb"))]  # the entry point installed beside this Python
MODELS = "lambert,phong"
#: A fit's natural key in the store (there is no options hash: see fit_keys).
KEY = "m.name, f.model, f.metric, f.bands"
BATCH_TIMEOUT_S = 600

pytestmark = pytest.mark.slow


def _ingest(url: str, n: int) -> None:
    with open_store(url) as s:
        for i in range(n):
            s.ingest(make_measurement(name=f"m{i}", seed=100 + i, n=1672))


def _fit(url: str, *extra: str) -> subprocess.Popen:
    env = {**os.environ, "COLUMNS": "1000"}  # one line per failure, not wrapped
    return subprocess.Popen([*BRDFDB, "fit", "--store", url, "--all", "--models", MODELS, *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def _fits(url: str) -> int:
    return sql(url, "SELECT COUNT(*) FROM fits")[0][0]


def fit_keys(url: str) -> dict[tuple, str]:
    """Each fit's natural key (material, model, metric, bands) and its parameters, and a check
    that no key is there twice (the store's UNIQUE (measurement_id, model, metric, bands))."""
    rows = sql(url, f"SELECT {KEY}, f.record FROM fits f JOIN measurements m ON m.id = f.measurement_id")
    keys = {tuple(r[:4]): _params(r[4]) for r in rows}
    assert len(keys) == len(rows), "a fit saved twice"
    return keys


def _params(record: str) -> str:
    import json

    return json.dumps(json.loads(record)["params"], sort_keys=True)


def _whole(url: str) -> None:
    """Nothing half-written: every fit reads back with its arrays (a trace always, a chain when
    its record has a sampled posterior), every array checks."""
    import json

    with open_store(url, read_only=True) as s:
        check = s.verify()
    assert check.problems == []
    arrays: dict[int, set[str]] = {}
    for fit_id, name in sql(url, "SELECT fit_id, name FROM fit_arrays"):
        arrays.setdefault(fit_id, set()).add(name)
    for fit_id, record in sql(url, "SELECT id, record FROM fits"):
        mcmc = json.loads(record).get("mcmc") or {}
        sampled = bool(mcmc.get("walkers"))  # a Laplace approximation (time limit) keeps no chain
        assert arrays.get(fit_id) == ({"trace", "chain"} if sampled else {"trace"}), fit_id


def test_a_statement_waits_for_a_restarting_server(pg_cluster):
    url = new_database(pg_cluster)
    _ingest(url, 1)
    with open_store(url) as s:
        pg_cluster.stop()
        restart = threading.Timer(1.5, pg_cluster.start)
        restart.start()
        t = time.monotonic()
        assert s.names() == ["m0"]  # waited for the server, connected again, read
        assert time.monotonic() - t >= 1.0
        restart.join()
        s.ingest(make_measurement(name="later", seed=5))
    assert sql(url, "SELECT name FROM measurements ORDER BY name") == [("later",), ("m0",)]


def test_a_transaction_the_server_takes_down_is_rolled_back_whole(pg_cluster):
    url = new_database(pg_cluster)
    _ingest(url, 1)
    before = store_state(url)
    lost = r"the connection to the server was lost .*nothing was changed"
    with open_store(url) as s:
        with pytest.raises(StoreError, match=lost), s.transaction() as conn:
            conn.execute("DELETE FROM sample_arrays")
            pg_cluster.stop()
            pg_cluster.start()
            conn.execute("DELETE FROM measurements")
        assert s.names() == ["m0"]  # the same store object works on, on a new connection
    assert store_state(url) == before


def test_a_batch_waits_for_a_restarted_server_and_loses_nothing(pg_cluster):
    url = new_database(pg_cluster)
    _ingest(url, 8)
    batch = _fit(url, "--jobs", "2", "--mcmc-time", "0.5")  # a posterior each: about a second a fit
    deadline = time.monotonic() + BATCH_TIMEOUT_S
    while _fits(url) < 2 and batch.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
    assert batch.poll() is None, "the batch ended before the server could be stopped"
    assert _fits(url) < 8 * 2
    pg_cluster.stop()
    time.sleep(2.0)
    pg_cluster.start()
    out, err = batch.communicate(timeout=BATCH_TIMEOUT_S)
    failed = [line for line in out.splitlines() if ": failed: " in line]
    if batch.returncode != 0:  # a fit the stop cut off (a save or a read under way): one line each
        assert "the reasons are above, the other fits are saved" in err
        assert failed and all("the connection to the server was lost" in line for line in failed), out
    _whole(url)
    again = _fit(url)  # a re-run fits only what is missing
    again.communicate(timeout=BATCH_TIMEOUT_S)
    assert again.returncode == 0
    assert len(fit_keys(url)) == 8 * 2
    _whole(url)


def test_two_batches_at_once_equal_one_sequential_run(pg_server):
    shared, alone = new_database(pg_server), new_database(pg_server)
    for url in (shared, alone):
        _ingest(url, 6)
    batches = [_fit(shared, "--no-uncertainty") for _ in range(2)]
    for b in batches:
        _, err = b.communicate(timeout=BATCH_TIMEOUT_S)
        assert b.returncode == 0, err
    sequential = _fit(alone, "--no-uncertainty")
    sequential.communicate(timeout=BATCH_TIMEOUT_S)
    assert sequential.returncode == 0
    together, one = fit_keys(shared), fit_keys(alone)
    assert len(one) == 6 * 2  # none missing
    assert together == one  # the same fits (deterministic), none twice
    _whole(shared)


def test_a_server_that_does_not_come_back_stops_the_command_in_one_line(pg_cluster, monkeypatch):
    from brdfdb.store import postgres

    url = new_database(pg_cluster)
    _ingest(url, 1)
    monkeypatch.setattr(postgres, "SERVER_WAIT_S", 1.0)
    with open_store(url) as s:
        pg_cluster.stop()
        try:
            with pytest.raises(StoreError, match=r"^cannot connect to postgresql://.*\(the server went away "
                                                 r"and did not come back within 1 s\)$") as err:
                s.names()
            assert "\n" not in str(err.value)
        finally:
            pg_cluster.start()
