"""``report --jobs N`` under kills: no worker outlives its parent, no staging folder is left.

Real ``brdfdb report`` processes (their own session, as in tests/fit/test_interrupt.py) on a
store of several materials; the parent is SIGKILLed (no handler can run) or SIGTERMed, or the
whole group is SIGKILLed in the middle of a page, while a material's figures are in a private
``.brdfdb-stage-*`` folder. Every wait is on a condition (processes in /proc, folders on disk),
bounded only by ``procs.HANG_S`` (tests/procs.py). The staging rules themselves (what a later
run may remove) are tried with planted folders: stale, live (locked by another process), young,
look-alikes, links.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from brdfdb import safeio
from brdfdb.safeio import STAGE_PREFIX, OutputRoot, remove_stale_stages
from brdfdb.store import Store
from tests import procs
from tests.stores import add_material

MATERIALS = 6


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("rp") / "s.sqlite"
    with Store(path) as s:
        for i in range(MATERIALS):
            add_material(s, f"m{i}", 300, seed=i + 1)
    return path


def _workers(pid: int) -> set[int]:
    """Live page workers of ``pid`` (spawned children; not multiprocessing's resource tracker)."""
    return procs.children(pid, workers_only=True)


def _stages(site: Path) -> list[Path]:
    return sorted(site.rglob(f"{STAGE_PREFIX}*")) if site.exists() else []


def _start(store: Path, site: Path, jobs: int = 2) -> subprocess.Popen:
    return procs.start(["report", "--all", "--jobs", str(jobs), "-o", str(site), "--store", str(store)])


def test_workers_die_with_a_killed_parent(store: Path, tmp_path: Path) -> None:
    """SIGKILL of the parent alone: its two page workers end too (the kernel's parent-death
    signal, SIGTERM, on which each removes its staging folder), none adopted by init."""
    site = tmp_path / "site"
    proc = _start(store, site)
    try:
        assert procs.wait_until(lambda: len(_workers(proc.pid)) == 2 and _stages(site), proc), \
            "the report ended before its workers were seen at work"
        workers = _workers(proc.pid)
        os.kill(proc.pid, signal.SIGKILL)  # the parent only: the workers are not signalled
        proc.wait()
        assert procs.wait_until(lambda: not any(map(procs.alive, workers))), \
            f"workers {sorted(w for w in workers if procs.alive(w))} outlived their killed parent"
    finally:
        procs.end(proc)
    assert _stages(site) == []  # each worker removed its own on the way out


@pytest.mark.parametrize("target", ["parent", "group"])
def test_sigterm_stops_the_report_and_removes_its_staging_folders(store: Path, tmp_path: Path,
                                                                  target: str) -> None:
    site = tmp_path / "site"
    proc = _start(store, site)
    try:
        assert procs.wait_until(lambda: len(_workers(proc.pid)) == 2 and _stages(site), proc)
        workers = _workers(proc.pid)
        (os.kill if target == "parent" else os.killpg)(proc.pid, signal.SIGTERM)
        _, err = proc.communicate(timeout=procs.HANG_S)
        assert procs.wait_until(lambda: not any(map(procs.alive, workers))), "a worker outlived the run"
    finally:
        procs.end(proc)
    assert proc.returncode == 143, err
    assert "Traceback" not in err and err.strip().count("\n") == 0, err
    assert "interrupted (SIGTERM)" in err
    assert _stages(site) == []


def test_the_next_run_removes_what_a_killed_run_left(store: Path, tmp_path: Path) -> None:
    """SIGKILL of the whole group while a page is staged leaves its ``.brdfdb-stage-*`` folder
    (nothing can run); the next report removes it and finishes."""
    site = tmp_path / "site"
    left: list[Path] = []
    for _ in range(5):  # the kill must land while a stage exists (it lives for part of a page)
        proc = _start(store, site, jobs=1)
        try:
            procs.kill_when(proc, lambda: bool(_stages(site)), poll_s=0.001)
        finally:
            procs.end(proc)
        left = _stages(site)
        if left:
            break
    assert left, "no kill landed while a page was staged"
    old = time.time() - 2 * safeio.STAGE_MIN_AGE_S  # past the guard for a stage being created
    for stage in left:
        os.utime(stage, (old, old))
    again = procs.run(["report", "--all", "--jobs", "1", "-o", str(site), "--store", str(store)])
    assert again.returncode == 0, again.stderr
    assert _stages(site) == []
    assert len(list((site / "materials").glob("*.html"))) == MATERIALS


# --- what a run may remove (planted folders, the function itself) ----------------------------

_LOCKER = """
import fcntl, os, sys, time
fd = os.open(sys.argv[1], os.O_RDONLY | os.O_DIRECTORY)
fcntl.flock(fd, fcntl.LOCK_EX)
print("locked", flush=True)
time.sleep(600)
"""


def _stage(folder: Path, age_s: float) -> Path:
    path = Path(tempfile.mkdtemp(dir=folder, prefix=STAGE_PREFIX))
    (path / "lobes.png").write_bytes(b"half-drawn")
    t = time.time() - age_s
    os.utime(path, (t, t))
    return path


def test_only_stale_stages_of_brdfdb_are_removed_never_through_links(tmp_path: Path) -> None:
    out = tmp_path / "site"
    mat = out / "materials" / "m"
    mat.mkdir(parents=True)
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "keep.txt").write_bytes(b"victim")
    old = 10 * safeio.STAGE_MIN_AGE_S
    stale = _stage(mat, old)
    os.symlink(victim, stale / "link")  # inside a stale stage: removed as a link, not followed
    os.utime(stale, (time.time() - old,) * 2)
    (mat / "export").mkdir()
    deep = _stage(mat / "export", old)  # a stage one level further down
    young = _stage(mat, 0)
    live = _stage(mat, old)
    locker = subprocess.Popen([sys.executable, "-c", _LOCKER, str(live)], stdout=subprocess.PIPE, text=True)
    try:
        assert locker.stdout.readline().strip() == "locked"
        os.utime(live, (time.time() - old,) * 2)
        lookalike = mat / f"{STAGE_PREFIX}my-notes"  # not a name mkdtemp makes
        lookalike.mkdir()
        plain = mat / "figures"
        plain.mkdir()
        as_file = mat / f"{STAGE_PREFIX}abcdefgh"
        as_file.write_bytes(b"a file, not a stage")
        linked = mat / f"{STAGE_PREFIX}zzzzzzzz"
        os.symlink(victim, linked)
        removed = remove_stale_stages(OutputRoot(out, create=False), out / "materials", now=time.time())
        assert sorted(removed) == sorted([stale, deep])
        assert not stale.exists() and not deep.exists()
        for kept in (young, live, lookalike, plain, as_file, linked):
            assert os.path.lexists(kept), kept
        assert (victim / "keep.txt").read_bytes() == b"victim" and os.listdir(victim) == ["keep.txt"]
    finally:
        locker.kill()
        locker.wait()
    # its process gone, the live stage is stale now
    assert remove_stale_stages(OutputRoot(out, create=False), out / "materials") == [live]
