"""Several brdfdb processes on one store: nothing lost, no "database is locked", same result.

Two ``brdfdb fit`` processes on different materials, an ``ingest`` and a ``report`` (plus
listings) run at once; the store must end as the same commands leave it run one after the
other. The store's own retry with backoff is tested directly with a writer that holds the lock
longer than SQLite's busy timeout.
"""

from __future__ import annotations

import shutil
import sqlite3
import threading
from pathlib import Path

import pytest

from brdfdb.store import Store, schema
from tests import procs
from tests.conftest import make_measurement

MODELS = "lambert,phong"


@pytest.fixture
def base_store(tmp_path) -> Path:
    path = tmp_path / "base.sqlite"
    with Store(path) as s:
        for i in range(4):
            s.ingest(make_measurement(n=400, name=f"m{i}", seed=i + 1))
    return path


def _commands(path: Path, shared_data: Path, out: Path) -> dict[str, list[str]]:
    fit = ["fit", "--store", str(path), "--models", MODELS, "--no-uncertainty"]
    return {
        "fit A": [*fit, "m0"],
        "fit B": [*fit, "m1"],
        "ingest": ["ingest", "--store", str(path), str(shared_data / "rgl_epfl" / "paper_white_rgb.bsdf")],
        "report": ["report", "m2", "--store", str(path), "-o", str(out), "--jobs", "1"],
        "ls": ["ls", "--json", "--store", str(path)],
    }


def _outcome(path: Path) -> tuple:
    names = [r[0] for r in procs.query(path, "SELECT name FROM measurements ORDER BY name")]
    return names, procs.fit_records(path)


@pytest.mark.slow
def test_fits_ingest_and_report_at_once_equal_the_sequential_run(base_store, shared_data, tmp_path):
    sequential, concurrent = tmp_path / "seq.sqlite", tmp_path / "con.sqlite"
    shutil.copy(base_store, sequential)
    shutil.copy(base_store, concurrent)
    for label, args in _commands(sequential, shared_data, tmp_path / "seq_site").items():
        result = procs.run(args)
        assert result.returncode == 0, (label, result.stderr)

    running = {label: procs.start(args)
               for label, args in _commands(concurrent, shared_data, tmp_path / "con_site").items()}
    for label, proc in running.items():
        out, err = proc.communicate(timeout=procs.RUN_TIMEOUT_S)
        assert proc.returncode == 0, (label, err)
        assert "locked" not in err + out and "busy" not in err, (label, err)
    procs.check_store(concurrent)
    assert _outcome(concurrent) == _outcome(sequential)
    assert len(procs.fit_records(concurrent)) == 2 * len(MODELS.split(","))
    assert (tmp_path / "con_site" / "index.html").exists()


def test_a_writer_waits_out_a_lock_held_past_the_busy_timeout(base_store):
    """Another connection holds the write lock for longer than SQLite waits: the store retries."""
    blocker = sqlite3.connect(base_store, isolation_level=None, check_same_thread=False)
    blocker.execute("BEGIN IMMEDIATE")
    blocker.execute("INSERT INTO metadata (measurement_id, ord, key, value) VALUES (1, 999, 'k', 'v')")
    schema.stamp_row(blocker, 1)  # a writer that keeps the catalogue checksum, as brdfdb does
    release = threading.Timer(1.0, lambda: blocker.execute("COMMIT"))
    with Store(base_store) as s:
        s._conn.execute("PRAGMA busy_timeout = 20")  # SQLite alone would give up after 20 ms
        impatient = sqlite3.connect(base_store, timeout=0.02, isolation_level=None)
        with pytest.raises(sqlite3.OperationalError, match="locked"):
            impatient.execute("BEGIN IMMEDIATE")  # what SQLite alone reports
        impatient.close()
        release.start()
        outcome = s.ingest(make_measurement(n=50, name="late", seed=42))
        release.join()
        assert outcome.status == "added"
        assert "late" in s.names()
        assert s.metadata("m0")["k"] == "v"  # the other writer's transaction committed too
    blocker.close()


@pytest.mark.slow
def test_many_writers_and_readers_lose_nothing(base_store):
    """Six processes, each adding measurements and fits in many short transactions, with readers."""
    import subprocess
    import sys
    import textwrap

    script = textwrap.dedent(f"""
        import sys
        from brdfdb.store import Store
        from tests.conftest import make_measurement
        k = int(sys.argv[1])
        with Store({str(base_store)!r}) as s:
            for j in range(15):
                name = f"w{{k}}_{{j}}"
                s.ingest(make_measurement(n=50, name=name, seed=10_000 + 100 * k + j))
                s.save_fit(name, {{"model": "lambert1760:default", "metric": "l2", "error": 0.5}}, {{}})
                assert len(s.names()) >= j + 1
    """)
    children = [subprocess.Popen([sys.executable, "-c", script, str(k)], env=procs.env(),
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for k in range(6)]
    for c in children:
        _, err = c.communicate(timeout=procs.RUN_TIMEOUT_S)
        assert c.returncode == 0, err
    procs.check_store(base_store)
    assert procs.count(base_store, "measurements") == 4 + 6 * 15
    assert procs.count(base_store, "fits") == 6 * 15
