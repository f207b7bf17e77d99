"""A full disk, a read-only store, a damaged file, a new store opened by many processes at once.

Each failing command prints one clear line and exits 1; the store is exactly as it was.
"""

from __future__ import annotations

import resource
import signal
import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from brdfdb.errors import StoreError
from brdfdb.store import Store
from tests.conftest import make_measurement
from tests.reliability import procs


@pytest.fixture
def store_path(tmp_path) -> Path:
    path = tmp_path / "s.sqlite"
    with Store(path) as s:
        s.ingest(make_measurement(n=300, name="kept"))
    return path


def _page_count(path: Path) -> int:
    return int(procs.query(path, "PRAGMA page_count")[0][0])


def _one_clean_line(result: subprocess.CompletedProcess, *words: str) -> None:
    assert result.returncode == 1, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("brdfdb: "), result.stderr
    assert "Traceback" not in result.stderr + result.stdout
    for word in words:
        assert word in lines[0], lines[0]


@pytest.mark.slow
def test_ingest_into_a_full_store(store_path, shared_data):
    big = shared_data / "rgl_epfl" / "paper_white_rgb.bsdf"
    before = procs.state(store_path)
    limit = _page_count(store_path) + 8  # room for a few pages, not for 129,600 samples
    args = ["ingest", "--store", str(store_path), str(big)]
    _one_clean_line(procs.run(args, faults=("--max-page-count", str(limit))), "full", "nothing was changed")
    procs.check_store(store_path)
    assert procs.state(store_path) == before
    assert procs.run(args).returncode == 0  # room again: the same command succeeds


@pytest.mark.slow
def test_ingest_on_a_disk_that_refuses_writes(store_path, shared_data):
    """A file-size limit (RLIMIT_FSIZE): the write fails at the OS, as on a full disk."""
    before = procs.state(store_path)
    limit = store_path.stat().st_size + 64 * 1024

    def limit_file_size() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a failed write, not a killed process
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    args = ["ingest", "--store", str(store_path), str(shared_data / "rgl_epfl" / "paper_white_rgb.bsdf")]
    result = procs.run(args, preexec_fn=limit_file_size)
    _one_clean_line(result, "cannot write the store", "nothing was changed")
    procs.check_store(store_path)
    assert procs.state(store_path) == before


def test_fit_saved_into_a_full_store_leaves_no_trace(store_path):
    with Store(store_path) as s:
        before = procs.state(store_path)
        s._conn.execute(f"PRAGMA max_page_count = {_page_count(store_path) + 2}")
        big = {"chain": np.random.default_rng(1).normal(size=(200_000, 4))}
        record = {"model": "lambert1760:default", "metric": "l2", "params": {"kd": [0.5]}, "error": 0.1}
        with pytest.raises(StoreError, match="full"):
            s.save_fit("kept", record, big)
        assert s.fits("kept") == []
    assert procs.state(store_path) == before
    procs.check_store(store_path)


@pytest.mark.slow
@pytest.mark.parametrize("command", [["ingest", "{file}"], ["rm", "kept"],
                                     ["ingest", "--replace", "--name", "kept", "{file}"]])
def test_writes_to_a_read_only_store_fail_cleanly(store_path, shared_data, command):
    file = str(shared_data / "cornell_astm" / "cayman.astm")
    before = procs.state(store_path)
    args = [a.replace("{file}", file) for a in command] + ["--store", str(store_path)]
    _one_clean_line(procs.run(args, faults=("--read-only",)), "read-only", "nothing was changed")
    assert procs.state(store_path) == before


@pytest.mark.slow
def test_reading_a_read_only_store_works(store_path):
    result = procs.run(["ls", "--store", str(store_path)], faults=("--read-only",))
    assert result.returncode == 0 and "kept" in result.stdout


@pytest.mark.parametrize("damage", ["truncate", "overwrite"])
def test_a_damaged_store_file_is_one_clean_error(store_path, damage):
    data = bytearray(store_path.read_bytes())
    if damage == "truncate":
        data = data[: len(data) // 2]
    else:
        data[8192:16384] = b"\xff" * 8192  # pages of the tables, after the schema page
    store_path.write_bytes(bytes(data))
    for args in (["ls"], ["show", "kept"], ["rm", "kept"]):
        result = procs.run([*args, "--store", str(store_path)])
        _one_clean_line(result, str(store_path))


@pytest.mark.slow
def test_many_processes_creating_one_store_at_once(tmp_path):
    """Six processes open a store that does not exist yet, at the same moment, and each ingests."""
    path = tmp_path / "new.sqlite"
    go = tmp_path / "go"
    script = textwrap.dedent(f"""
        import sys, time
        from pathlib import Path
        from brdfdb.store import Store
        from tests.conftest import make_measurement
        while not Path({str(go)!r}).exists():
            time.sleep(0.001)
        with Store({str(path)!r}) as s:
            s.ingest(make_measurement(n=200, name="p" + sys.argv[1], seed=int(sys.argv[1]) + 1))
    """)
    children = [subprocess.Popen([sys.executable, "-c", script, str(i)], env=procs.env(),
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for i in range(6)]
    go.touch()
    outcomes = [(c.wait(timeout=procs.RUN_TIMEOUT_S), c.stderr.read() if c.stderr else "") for c in children]
    assert all(rc == 0 for rc, _ in outcomes), outcomes
    names = sorted(r[0] for r in procs.query(path, "SELECT name FROM measurements"))
    assert names == [f"p{i}" for i in range(6)]
    procs.check_store(path)


def test_a_failed_commit_is_rolled_back_and_reported(store_path, monkeypatch):
    """COMMIT itself failing (e.g. I/O error at the last write): one StoreError, store unchanged."""
    before = procs.state(store_path)
    with Store(store_path) as s:
        real = s._conn

        class FailingCommit:
            def __getattr__(self, name):
                return getattr(real, name)

            def execute(self, sql, *args):
                if sql == "COMMIT":
                    raise sqlite3.OperationalError("disk I/O error")
                return real.execute(sql, *args)

        s._conn = FailingCommit()
        with pytest.raises(StoreError, match="nothing was changed"):
            s.ingest(make_measurement(n=50, name="lost", seed=5))
        assert not real.in_transaction
        s._conn = real
        assert s.names() == ["kept"]
    assert procs.state(store_path) == before
