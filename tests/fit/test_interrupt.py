"""Ctrl-C in ``brdfdb fit --all``: every completed fit stays in the store, a re-run does the rest.

The CLI runs as a subprocess in its own session; SIGINT goes to the whole process group (as a
terminal's Ctrl-C does: parent and worker processes) once some fits are in the store.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from brdfdb.fit.synthetic import random_directions, synthetic_measurement
from brdfdb.measurement import Channels
from brdfdb.models import get_model
from brdfdb.store import Store

REPO = Path(__file__).resolve().parents[2]
MATERIALS = 6
MODELS = ("lambert1760:default", "blinn1977:classic", "cook_torrance1982:beckmann_schlick")
TIMEOUT_S = 300


def _env() -> dict[str, str]:
    e = dict(os.environ, PYTHONPATH=str(REPO), NO_COLOR="1", TERM="dumb")
    e.pop("BRDFDB_STORE", None)
    return e


def _fit_args(store: Path, jobs: int) -> list[str]:
    return [sys.executable, "-m", "brdfdb.cli.main", "fit", "--all", "--models", ",".join(MODELS),
            "--jobs", str(jobs), "--store", str(store)]


def _fits(store: Path) -> dict[tuple[str, str], dict]:
    with Store(store, read_only=True) as s:
        return {(name, f["model"]): f for name in s.names() for f in s.fits(name)}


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
            # distinct identities: the store keys measurements by the sha256 of their source
            assert s.ingest(replace(m, source=replace(m.source, sha256=f"synthetic-m{i}"))).status == "added"
    return path


@pytest.mark.parametrize("jobs", [1, 2])
def test_sigint_keeps_completed_fits_and_rerun_finishes(store: Path, jobs: int) -> None:
    proc = subprocess.Popen(_fit_args(store, jobs), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=_env(), start_new_session=True)
    deadline = time.monotonic() + TIMEOUT_S
    try:
        while proc.poll() is None and len(_fits(store)) < 2 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert proc.poll() is None, "the batch ended before it could be interrupted"
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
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
        assert rec["errors"].keys() == {"l2", "log", "cbrt", "rel"} and rec["mcmc"] is not None
    with Store(store, read_only=True) as s:
        assert s.integrity_check() == "ok"
        for rec in kept.values():
            assert "chain" in s.fit_arrays(rec["id"])

    again = subprocess.run(_fit_args(store, jobs), capture_output=True, text=True, env=_env(),
                           timeout=TIMEOUT_S)
    assert again.returncode == 0, again.stderr
    assert again.stdout.count("fitted already") == len(kept)  # the kept fits are not redone
    done = _fits(store)
    assert len(done) == total
    for key, rec in kept.items():
        assert done[key]["id"] == rec["id"]
