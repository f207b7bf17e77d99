"""Ctrl-C and SIGTERM in ``brdfdb fit --all``: every completed fit stays in the store, a re-run
does the rest; and the worker processes of ``--jobs`` never outlive the parent, even a SIGKILL.

The CLI runs as a subprocess in its own session; SIGINT goes to the whole process group (as a
terminal's Ctrl-C does: parent and worker processes) once some fits are in the store, SIGTERM
to the parent alone (``kill PID``) or to the group. Every wait is on a condition (fits in the
store, processes in /proc), bounded only by ``procs.HANG_S`` (tests/procs.py).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from brdfdb.fit.synthetic import synthetic_measurement
from brdfdb.measurement import Channels
from brdfdb.models import get_model
from brdfdb.records import FitRecord
from brdfdb.store import Store
from tests import procs
from tests.directions import random_directions

MATERIALS = 6
MODELS = ("lambert1760:default", "blinn1977:classic", "cook_torrance1982:beckmann_schlick")


def _fit_args(store: Path, jobs: int) -> list[str]:
    return [sys.executable, "-m", "brdfdb.cli.main", "fit", "--all", "--models", ",".join(MODELS),
            "--jobs", str(jobs), "--store", str(store)]


def _fits(store: Path) -> dict[tuple[str, str], FitRecord]:
    with Store(store, read_only=True) as s:
        return {(name, f.model): f for name in s.names() for f in s.fits(name)}


@pytest.fixture
def store(tmp_path: Path) -> Path:
    path = tmp_path / "s.sqlite"
    rng = np.random.default_rng(3)
    model = get_model("blinn1977:classic")
    with Store(path) as s:
        for i in range(MATERIALS):
            wi, wo = random_directions(400, rng)
            m = synthetic_measurement(model, {"kd": [0.3], "ks": [1.0 + i], "n": 50.0 * (i + 1)}, wi, wo,
                                      0.01, rng, name=f"m{i}", channels=Channels(names=("v",)))
            assert s.ingest(m).status == "added"  # other samples: another identity
    return path


def _start(store: Path, jobs: int) -> subprocess.Popen:
    return subprocess.Popen(_fit_args(store, jobs), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=procs.env(), start_new_session=True)


@pytest.mark.parametrize("jobs", [1, 2])
def test_sigint_keeps_completed_fits_and_rerun_finishes(store: Path, jobs: int) -> None:
    proc = _start(store, jobs)
    try:
        procs.wait_until(lambda: len(_fits(store)) >= 2, proc)
        assert proc.poll() is None, "the batch ended before it could be interrupted"
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=procs.HANG_S)
    finally:
        procs.end(proc)
    assert proc.returncode != 0  # interrupted, not finished
    assert "Traceback" not in err, err
    kept = _fits(store)
    total = MATERIALS * len(MODELS)
    assert 2 <= len(kept) < total
    # the message counts what the store kept (the store started empty) and says how to go on
    assert f"interrupted; {len(kept)} fits saved by this run" in err, err
    assert "Run the same command again to resume" in err
    assert proc.returncode == 130  # the shell's code for a process ended by SIGINT
    for rec in kept.values():  # complete records, none half-written
        assert rec.errors.keys() == {"l2", "log", "cbrt", "rel"} and rec.mcmc is not None
    with Store(store, read_only=True) as s:
        assert s.integrity_check() == "ok"
        for rec in kept.values():
            assert "chain" in s.fit_arrays(rec.id)

    again = subprocess.run(_fit_args(store, jobs), capture_output=True, text=True, env=procs.env(),
                           timeout=procs.HANG_S)
    assert again.returncode == 0, again.stderr
    assert again.stdout.count("fitted already") == len(kept)  # the kept fits are not redone
    done = _fits(store)
    assert len(done) == total
    for key, rec in kept.items():
        assert done[key].id == rec.id


@pytest.mark.parametrize(("jobs", "target"), [(1, "parent"), (2, "parent"), (2, "group")])
def test_sigterm_is_handled_like_ctrl_c(store: Path, jobs: int, target: str) -> None:
    """``kill PID`` (SIGTERM to the parent alone) or a SIGTERM to the whole group: the finished fits
    are kept and counted as after Ctrl-C, exit status 143 (128 + SIGTERM), no worker left."""
    proc = _start(store, jobs)
    try:
        procs.wait_until(lambda: len(_fits(store)) >= 1 and len(procs.children(proc.pid)) >= jobs - 1, proc)
        assert proc.poll() is None, "the batch ended before it could be terminated"
        workers = procs.children(proc.pid)
        assert len(workers) == (2 if jobs == 2 else 0)
        (os.kill if target == "parent" else os.killpg)(proc.pid, signal.SIGTERM)
        _, err = proc.communicate(timeout=procs.HANG_S)
        assert procs.wait_until(lambda: not any(map(procs.alive, workers))), "a worker outlived the run"
    finally:
        procs.end(proc)
    assert "Traceback" not in err, err
    kept = _fits(store)
    assert 1 <= len(kept) < MATERIALS * len(MODELS)
    n = len(kept)
    assert f"brdfdb: interrupted (SIGTERM); {n} fit{'' if n == 1 else 's'} saved by this run" in err, err
    assert "Run the same command again to resume" in err
    assert proc.returncode == 143
    with Store(store, read_only=True) as s:
        assert s.integrity_check() == "ok"


def test_workers_die_with_a_killed_parent(store: Path) -> None:
    """SIGKILL of the parent of ``fit --jobs 2`` (no handler can run): the workers end too, not
    left behind adopted by init to finish their fits and then wait for jobs forever."""
    proc = _start(store, 2)
    try:
        procs.wait_until(lambda: len(_fits(store)) >= 1 and len(procs.children(proc.pid)) >= 2, proc)
        assert proc.poll() is None, "the batch ended before it could be killed"
        workers = procs.children(proc.pid)
        assert len(workers) == 2
        os.kill(proc.pid, signal.SIGKILL)  # the parent only: its workers are not signalled
        proc.wait()
        assert procs.wait_until(lambda: not any(map(procs.alive, workers))), \
            f"workers {sorted(w for w in workers if procs.alive(w))} outlived their killed parent"
    finally:
        procs.end(proc)
    with Store(store, read_only=True) as s:
        assert s.integrity_check() == "ok"


def test_parent_watch_ends_an_orphan_without_prctl(tmp_path: Path) -> None:
    """The portable fallback alone (no prctl): a process running ``watch_parent`` ends once its
    parent is SIGKILLed and it is adopted."""
    pid_file = tmp_path / "child.pid"
    script = (
        "import os, sys, time\n"
        "from brdfdb.workers import watch_parent\n"
        "if os.fork() == 0:\n"
        "    start = os.getppid()\n"
        f"    open({str(pid_file)!r} + '.tmp', 'w').write(str(os.getpid()))\n"
        f"    os.rename({str(pid_file)!r} + '.tmp', {str(pid_file)!r})\n"
        "    watch_parent(start)\n"
        "    os._exit(0)\n"
        "time.sleep(3600)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script], env=procs.env(), start_new_session=True)
    try:
        assert procs.wait_until(pid_file.exists, proc), "the child did not start"
        child = int(pid_file.read_text())
        assert procs.alive(child)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        assert procs.wait_until(lambda: not procs.alive(child)), "the orphan kept running"
    finally:
        procs.end(proc)
