"""SIGKILL in the middle of ``brdfdb ingest`` and ``brdfdb fit --all``: the store stays whole.

Kill points are exact where they can be (the process kills itself just before a given SQL
statement, ``killpoint.py``) and, for a large ingest, taken while SQLite is writing pages (the
write-ahead log has grown past a size). After each kill: ``PRAGMA integrity_check`` is ok,
nothing half-ingested or half-fitted is visible, what was committed is intact, and running the
same command again finishes the job.
"""

from __future__ import annotations

import signal
from pathlib import Path

import numpy as np
import pytest

from brdfdb import io as bio
from brdfdb.store import Store
from tests import procs
from tests.conftest import make_measurement
from tests.reliability.fuzzing import merl_seeds

KILLED = -signal.SIGKILL


@pytest.fixture
def store_with_one(tmp_path) -> Path:
    """A store that already holds a measurement, which every kill must leave intact."""
    path = tmp_path / "s.sqlite"
    with Store(path) as s:
        s.ingest(make_measurement(n=300, name="kept"))
    return path


def _assert_same_measurement(store_path: Path, name: str, file: Path) -> None:
    expected = bio.read_measurement(file)
    with Store(store_path, read_only=True) as s:
        got = s.load(name)
    np.testing.assert_array_equal(got.angles, expected.angles)
    np.testing.assert_array_equal(got.values, expected.values)
    np.testing.assert_array_equal(got.valid, expected.valid)


@pytest.mark.slow
@pytest.mark.parametrize("kill_at", [
    ("BEGIN IMMEDIATE", 1),                # file read, nothing written yet
    ("INSERT INTO metadata", 1),           # catalogue row written
    ("INSERT OR IGNORE INTO sources", 1),  # source bytes next
    ("INSERT INTO sample_arrays", 3),      # two of the arrays written
    ("COMMIT", 1),                         # everything written, not committed
])
def test_ingest_killed_at_each_step(store_with_one, shared_data, kill_at):
    big = shared_data / "rgl_epfl" / "paper_white_rgb.bsdf"
    before = procs.state(store_with_one)
    args = ["ingest", "--store", str(store_with_one), str(big)]
    assert procs.run(args, kill_at).returncode == KILLED
    procs.check_store(store_with_one)
    assert procs.state(store_with_one) == before  # nothing of the killed transaction is visible
    again = procs.run(args)
    assert again.returncode == 0, again.stderr
    assert "added 'paper_white_rgb'" in again.stdout
    procs.check_store(store_with_one)
    _assert_same_measurement(store_with_one, "paper_white_rgb", big)


@pytest.mark.slow
def test_ingest_of_a_large_file_killed_while_sqlite_writes_pages(store_with_one, tmp_path):
    """A 35 MB MERL file (~100 MB of arrays): killed once the write-ahead log holds 16 MB."""
    big = tmp_path / "large.binary"
    big.write_bytes(merl_seeds()[0])
    wal = Path(f"{store_with_one}-wal")
    before = procs.state(store_with_one)
    args = ["ingest", "--store", str(store_with_one), str(big)]
    proc = procs.start(args)
    assert procs.kill_when(proc, lambda: wal.exists() and wal.stat().st_size > 16 << 20), \
        f"the ingest ended before its log grew: {proc.stderr.read() if proc.stderr else ''}"
    procs.check_store(store_with_one)
    assert procs.state(store_with_one) == before
    again = procs.run(args)
    assert again.returncode == 0, again.stderr
    procs.check_store(store_with_one)
    _assert_same_measurement(store_with_one, "large", big)


@pytest.mark.slow
def test_ingest_of_several_files_resumes_after_a_kill(store_with_one, shared_data):
    """Killed before the second file's transaction: the first is whole, a re-run adds the rest."""
    files = [shared_data / "cornell_astm" / "cayman.astm", shared_data / "rgl_epfl" / "paper_white_rgb.bsdf"]
    args = ["ingest", "--store", str(store_with_one), *map(str, files)]
    assert procs.run(args, ("BEGIN IMMEDIATE", 2)).returncode == KILLED
    procs.check_store(store_with_one)
    assert sorted(procs.query(store_with_one, "SELECT name FROM measurements")) == [("cayman",), ("kept",)]
    _assert_same_measurement(store_with_one, "cayman", files[0])
    again = procs.run(args)
    assert again.returncode == 0, again.stderr
    assert "already stored as 'cayman'" in again.stdout and "added 'paper_white_rgb'" in again.stdout
    procs.check_store(store_with_one)
    _assert_same_measurement(store_with_one, "paper_white_rgb", files[1])


# ---------------------------------------------------------------------------------------------
# fit --all


MODELS = "lambert,phong"
N_MATERIALS = 6


@pytest.fixture
def fit_store(tmp_path) -> Path:
    path = tmp_path / "fits.sqlite"
    with Store(path) as s:
        for i in range(N_MATERIALS):
            s.ingest(make_measurement(n=400, name=f"m{i}", seed=i + 1))
    return path


def _fit_args(path: Path, jobs: int) -> list[str]:
    return ["fit", "--all", "--store", str(path), "--models", MODELS, "--no-uncertainty", "--jobs", str(jobs)]


def _fits_by_id(path: Path) -> dict[int, tuple]:
    return {r[0]: r[1:] for r in procs.query(path, "SELECT id, measurement_id, model, record FROM fits")}


def _check_finished(path: Path, committed: dict[int, tuple]) -> None:
    """Every (material, model) fitted once; the fits committed before the kill kept as they were."""
    procs.check_store(path)
    assert len(procs.fit_records(path)) == N_MATERIALS * len(MODELS.split(","))
    after = _fits_by_id(path)
    for fit_id, row in committed.items():
        assert after.get(fit_id) == row, f"fit {fit_id}, committed before the kill, changed or vanished"
    with Store(path, read_only=True) as s:
        for name in s.names():
            for rec in s.fits(name):
                arrays = s.fit_arrays(rec.id)
                assert all(np.all(np.isfinite(a)) for a in arrays.values() if a.dtype.kind == "f")


@pytest.mark.slow
def test_fit_all_killed_between_two_fits(fit_store):
    """Serial batch killed just before its third fit commits: two fits stay, a re-run does the rest."""
    args = _fit_args(fit_store, jobs=1)
    assert procs.run(args, ("COMMIT", 3)).returncode == KILLED
    procs.check_store(fit_store)
    committed = _fits_by_id(fit_store)
    assert len(committed) == 2
    again = procs.run(args)
    assert again.returncode == 0, again.stderr
    _check_finished(fit_store, committed)
    assert again.stdout.count("fitted already; skipped") == 2


@pytest.mark.slow
def test_fit_all_with_workers_killed_mid_batch(fit_store):
    """Two worker processes, the whole process group killed once three fits are in the store."""
    args = _fit_args(fit_store, jobs=2)
    proc = procs.start(args)
    assert procs.kill_when(proc, lambda: procs.count(fit_store, "fits") >= 3), "the batch ended first"
    procs.check_store(fit_store)
    committed = _fits_by_id(fit_store)
    assert 3 <= len(committed) < N_MATERIALS * 2 + 1
    again = procs.run(args)
    assert again.returncode == 0, again.stderr
    _check_finished(fit_store, committed)
