"""Ctrl-C in ``brdfdb fit --all --executor dask`` (its own LocalCluster): as with the local pool,
the finished fits are kept and counted, exit 130, no worker process is left, and the same
command finishes the rest without fitting a kept one again."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from brdfdb.fit.synthetic import synthetic_measurement
from brdfdb.measurement import Channels
from brdfdb.models import get_model
from brdfdb.store import Store
from tests.directions import random_directions

pytest.importorskip("distributed")

REPO = Path(__file__).resolve().parents[2]
MATERIALS = 6
#: Reaching this bound on any wait is a hang, and fails the test; it is no speed requirement.
HANG_S = 600


def _args(store: Path) -> list[str]:
    return [sys.executable, "-m", "brdfdb.cli.main", "fit", "--all", "--models",
            "lambert,blinn-phong,cook-torrance", "--executor", "dask", "--jobs", "2", "--store", str(store)]


def _env() -> dict[str, str]:
    e = dict(os.environ, PYTHONPATH=str(REPO), NO_COLOR="1", TERM="dumb")
    e.pop("BRDFDB_STORE", None)
    return e


def _fits(store: Path) -> dict[tuple[str, str], int]:
    with Store(store, read_only=True) as s:
        return {(n, f.model): int(f.id) for n in s.names() for f in s.fits(n)}


def _group(pgid: int) -> list[int]:
    """Live processes of a process group (Linux /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            out.append(int(stat.parent.name))
    return out


def test_ctrl_c_keeps_finished_fits_and_leaves_no_worker(tmp_path: Path) -> None:
    store = tmp_path / "s.sqlite"
    rng = np.random.default_rng(3)
    model = get_model("blinn1977:classic")
    with Store(store) as s:
        for i in range(MATERIALS):
            wi, wo = random_directions(400, rng)
            s.ingest(synthetic_measurement(model, {"kd": [0.3], "ks": [1.0 + i], "n": 50.0 * (i + 1)}, wi, wo,
                                           0.01, rng, name=f"m{i}", channels=Channels(names=("v",))))
    proc = subprocess.Popen(_args(store), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=_env(), start_new_session=True)
    try:
        deadline = time.monotonic() + HANG_S
        while len(_fits(store)) < 2 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert proc.poll() is None, "the batch ended before it could be interrupted"
        os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole group
        out, err = proc.communicate(timeout=HANG_S)
        deadline = time.monotonic() + 60
        while _group(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert _group(proc.pid) == [], "a Dask worker outlived the run"
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130 and "Traceback" not in err, err
    assert "Dask dashboard: http" in out
    kept = _fits(store)
    assert 2 <= len(kept) < MATERIALS * 3
    assert f"interrupted; {len(kept)} fits saved by this run" in err
    again = subprocess.run(_args(store), capture_output=True, text=True, env=_env(), timeout=HANG_S)
    assert again.returncode == 0, again.stderr
    assert again.stdout.count("fitted already") == len(kept)
    done = _fits(store)
    assert len(done) == MATERIALS * 3 and all(done[k] == v for k, v in kept.items())
