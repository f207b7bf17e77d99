"""The Dask executor on a real LocalCluster (2 worker processes): the same fits as the local
pool, and a worker SIGKILLed in the middle of a corpus fit costs nothing (its task runs again on
the other worker; every fit saved once)."""

from __future__ import annotations

import logging
import os
import signal
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from brdfdb.fit.fitter import FitOptions
from brdfdb.fit.synthetic import synthetic_measurement
from brdfdb.jobs.fit_batch import run_batch
from brdfdb.measurement import Channels
from brdfdb.models import get_model
from brdfdb.store import Store
from tests.directions import random_directions

distributed = pytest.importorskip("distributed")

MATERIALS = 6
MODELS = ["lambert1760:default", "blinn1977:classic"]
OPTIONS = FitOptions(uncertainty=False)


def _corpus(path: Path) -> Path:
    rng = np.random.default_rng(5)
    model = get_model("blinn1977:classic")
    with Store(path) as s:
        for i in range(MATERIALS):
            wi, wo = random_directions(300, rng)
            m = synthetic_measurement(model, {"kd": [0.2 + 0.05 * i], "ks": [1.0 + i], "n": 30.0 * (i + 1)},
                                      wi, wo, 0.01, rng, name=f"m{i}", channels=Channels(names=("v",)))
            s.ingest(m)
    return path


def _fits(path: Path) -> dict[tuple[str, str], tuple]:
    with Store(path, read_only=True) as s:
        out = {}
        for name in s.names():
            for f in s.fits(name):
                assert (name, f.model) not in out, "a fit saved twice"
                out[(name, f.model)] = (f.error, {k: np.round(np.asarray(v, float), 10).tolist()
                                                  for k, v in f.params.items()})
        return out


@pytest.fixture(scope="module")
def cluster():
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=40) as c:
        yield c


@pytest.fixture(scope="module")
def sequential(tmp_path_factory) -> dict:
    path = _corpus(tmp_path_factory.mktemp("seq") / "s.sqlite")
    report = run_batch(path, [f"m{i}" for i in range(MATERIALS)], MODELS, OPTIONS, jobs=1)
    assert not report.failures
    return _fits(path)


def _dask(cluster):
    from brdfdb.jobs.dask_executor import DaskExecutor

    return lambda n: DaskExecutor(cluster.scheduler_address)


@pytest.mark.parametrize("transfer", ["load", "send"])
def test_dask_gives_the_fits_of_a_sequential_run(cluster, sequential, tmp_path, transfer: str) -> None:
    """Loaded on the worker or scattered to it, the same fits as one process fitting in turn."""
    path = _corpus(tmp_path / "d.sqlite")
    done = []
    report = run_batch(path, [f"m{i}" for i in range(MATERIALS)], MODELS, OPTIONS, transfer=transfer,
                       executor=_dask(cluster), on_done=lambda job, total: done.append((job.material, total)))
    assert not report.failures and len(report.rows) == MATERIALS * len(MODELS)
    assert sorted(done) == [(f"m{i}", MATERIALS) for i in range(MATERIALS)]  # materials done / total
    assert _fits(path) == sequential


def test_a_killed_worker_costs_no_fit(cluster, sequential, tmp_path) -> None:
    path = _corpus(tmp_path / "k.sqlite")
    with distributed.Client(cluster) as client:
        pids = list(client.run(os.getpid).values())
    killed = []

    def kill_one_once_started(job, total: int) -> None:
        if not killed:  # one material done: the others are in flight on both workers
            os.kill(pids[0], signal.SIGKILL)
            killed.append(pids[0])

    report = run_batch(path, [f"m{i}" for i in range(MATERIALS)], MODELS, OPTIONS,
                       executor=_dask(cluster), on_done=kill_one_once_started)
    assert killed, "no worker was killed"
    assert not report.failures, report.failures
    assert _fits(path) == sequential  # same fits, none missing, none twice


def test_a_bad_scheduler_is_one_line_and_changes_nothing(tmp_path, capsys) -> None:
    from brdfdb.cli.main import main
    from tests.conftest import store_state

    path = _corpus(tmp_path / "b.sqlite")
    before = store_state(path)
    cases = {
        ("--executor", "dask", "--scheduler", "not-an-address"): "--scheduler not-an-address: cannot reach",
        ("--scheduler", "tcp://127.0.0.1:8786"): "--scheduler needs --executor dask",
    }
    for args, words in cases.items():
        code = main(["fit", "--all", "--no-uncertainty", *args, "--store", str(path)])
        err = capsys.readouterr().err
        assert code == 1 and err.startswith("brdfdb: ") and err.count("\n") == 1, err
        assert words in err
    assert store_state(path) == before



#: Run in a process of its own: a second LocalCluster beside the module's would share its loop.
_SETTINGS_SCRIPT = """
import os
import dask
from brdfdb.jobs.dask_executor import DaskExecutor

def settings(_):
    from distributed import get_worker

    profiling = bool(dask.config.get("distributed.worker.profile.enabled"))
    monitor = get_worker().memory_manager.memory_monitor_interval
    tick = dask.config.get("distributed.admin.tick.interval")
    return profiling, os.environ.get("MALLOC_TRIM_THRESHOLD_"), tick, monitor

def stealing(dask_scheduler):
    return "stealing" in dask_scheduler.extensions, dask_scheduler.WORKER_SATURATION

def quiet_close():
    import logging
    from brdfdb.jobs.dask_executor import ClosingHeartbeatFilter
    return any(isinstance(f, ClosingHeartbeatFilter) for f in logging.getLogger("distributed.worker").filters)

if __name__ == "__main__":
    with DaskExecutor(workers=1) as ex:
        print([r for _, r, _ in ex.completed([ex.submit(settings, 0)])][0])
        print("stealing", ex._client.run_on_scheduler(stealing))
        print("quiet close", list(ex._client.run(quiet_close).values()))
"""


def test_own_cluster_runs_without_profiler_and_fixed_trim_threshold_and_polls_less(tmp_path: Path) -> None:
    """The LocalCluster the command starts hands its settings to its worker processes, its
    scheduler hands each worker one task at a time without work stealing, and its workers close
    without a heartbeat traceback."""
    import subprocess
    import sys

    from tests import procs

    script = tmp_path / "settings.py"
    script.write_text(_SETTINGS_SCRIPT)
    env = procs.env()
    # the module's LocalCluster put Dask's value into this process's environment (its nannies live
    # here): the command's own environment would not have it
    env.pop("MALLOC_TRIM_THRESHOLD_", None)
    ran = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=env,
                         timeout=procs.RUN_TIMEOUT_S)
    assert ran.returncode == 0, ran.stderr
    # 0.5 s: the memory manager's interval in seconds, as the worker read it from the setting
    assert ran.stdout.strip().splitlines()[-3:] == ["(False, None, '200ms', 0.5)", "stealing (False, 1.0)",
                                                    "quiet close [True]"]


def _heartbeat_record(message: str) -> logging.LogRecord:
    return logging.LogRecord("distributed.worker", logging.ERROR, "worker.py", 1, message, None, None)


@pytest.mark.parametrize("status", ["closing", "closing_gracefully", "closed"])
def test_a_closing_worker_logs_no_heartbeat_traceback(status: str) -> None:
    """Dask's close shuts a worker's connections under an in-flight heartbeat (its #7105): that
    record is dropped once the worker is closing; its other records are kept."""
    from distributed.core import Status

    from brdfdb.jobs.dask_executor import ClosingHeartbeatFilter

    quiet = ClosingHeartbeatFilter(SimpleNamespace(status=Status[status]))
    assert not quiet.filter(_heartbeat_record("Failed to communicate with scheduler during heartbeat."))
    assert quiet.filter(_heartbeat_record("Unexpected exception during heartbeat. Closing worker."))


def test_a_running_worker_still_logs_a_failed_heartbeat() -> None:
    from distributed.core import Status

    from brdfdb.jobs.dask_executor import ClosingHeartbeatFilter

    running = ClosingHeartbeatFilter(SimpleNamespace(status=Status.running))
    assert running.filter(_heartbeat_record("Failed to communicate with scheduler during heartbeat."))
