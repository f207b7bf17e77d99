"""Corpus fit time on the executors, side by side: local 1 and 2 processes, Dask LocalCluster 1
and 2 workers (the measurement loaded on the worker, and sent by scatter), the parallel
efficiency on 2 workers, the scheduler's overhead per task and the bytes a task moves; and the
machine's own ceiling: the same fits in two bare processes at once, with no executor at all.

The corpus is synthetic (``brdfdb.fit.synthetic``), from known Blinn-Phong materials with 1%
noise: Cornell-sized materials (1,672 scattered RGB pairs, as the ASTM files) and MERL-grid
materials (1,458,000 pairs), each fitted with Lambert and Blinn-Phong without the posterior
(0.1 s a Cornell-sized task). In each round, the first ``BENCH_SCALING_DEFAULT_FIT`` (default
12) Cornell-sized ones are also fitted as ``brdfdb fit --all`` fits with no options (the default
models and the posterior: tasks of about 5 s, the size a task was planned as) on Dask, 1 and 2
workers on clusters of their own, in turn first (so a drift of the machine's speed cancels).
``BENCH_SCALING_MATERIALS`` and ``BENCH_SCALING_MERL`` set the corpus (default 200 and 8, the
corpus the scaling figures of docs/scaling.md are for), ``BENCH_SCALING_REPEATS`` the rounds
(default 3). A round runs local 1 and 2 processes and Dask 1 and 2 workers one after another, so
that a slow spell of the machine falls on all four and not on one configuration's every run. Each
time printed is the best of its rounds (noise only adds time); the parallel efficiency is each
round's own (its 1-worker time over twice its 2-worker time: a pair measured minutes apart, not a
quarter of an hour), their median headlined, and the best-against-best ratio beside it. Each
run starts from a copy of the same store; cluster start-up is timed apart from the fits.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from brdfdb.fit.fitter import FitOptions
from brdfdb.fit.synthetic import merl_measurement, synthetic_measurement
from brdfdb.jobs.fit_batch import DEFAULT_MODELS, Job, fit_task, run_batch
from brdfdb.models import get_model, resolve_models
from brdfdb.store import Store
from tests.directions import random_directions

MATERIALS = int(os.environ.get("BENCH_SCALING_MATERIALS", "200"))
MERL_MATERIALS = int(os.environ.get("BENCH_SCALING_MERL", "8"))
#: Pairs of a Cornell ASTM file.
PAIRS = 1672
MODELS = ["lambert1760:default", "blinn1977:classic"]
OPTIONS = FitOptions(uncertainty=False)
#: No-op tasks timed for the per-task overhead.
OVERHEAD_TASKS = 400
#: Materials of the corpus (evenly spread) fitted by bare processes for the machine's ceiling.
BARE_TASKS = 24
#: Cornell-sized materials of the corpus also fitted as ``brdfdb fit --all`` fits with no options
#: (its default models and the posterior): tasks of about 5 s, against the light fit's 0.1 s,
#: where Dask's per-task cost in the command's process is no longer a share of the fits' cores.
DEFAULT_FIT_MATERIALS = int(os.environ.get("BENCH_SCALING_DEFAULT_FIT", "12"))
DEFAULT_FIT = (list(resolve_models(DEFAULT_MODELS)), FitOptions())


def _corpus(path: Path, materials: int = MATERIALS, merl_materials: int = MERL_MATERIALS) -> list[str]:
    """The corpus' store; its first Cornell-sized materials are the same whatever the counts."""
    rng = np.random.default_rng(2026)
    model = get_model("blinn1977:classic")
    names = []
    with Store(path) as s:
        for i in range(materials):
            wi, wo = random_directions(PAIRS, rng)
            kd = list(rng.uniform(0.05, 0.5, 3))
            ks = list(rng.uniform(0.2, 3.0, 3))
            m = synthetic_measurement(model, {"kd": kd, "ks": ks, "n": float(rng.uniform(5, 400))}, wi, wo,
                                      0.01, rng, name=f"c{i:03d}")
            s.ingest(m)
            names.append(m.name)
        for i in range(merl_materials):
            params = {"kd": list(rng.uniform(0.05, 0.5, 3)), "ks": list(rng.uniform(0.2, 3.0, 3)),
                      "n": float(rng.uniform(5, 400))}
            m = merl_measurement(model, params, 0.01, rng, name=f"merl{i:02d}")
            s.ingest(m)
            names.append(m.name)
    return names


#: Rounds of the four configurations; each figure is the best of its rounds.
REPEATS = int(os.environ.get("BENCH_SCALING_REPEATS", "3"))


def _timed(template: Path, tmp: Path, tag: str, names: list[str], models: list[str] = MODELS,
           options: FitOptions = OPTIONS, **batch) -> float:
    """Seconds of one corpus fit, from a fresh copy of the store."""
    path = tmp / f"{tag}.sqlite"
    shutil.copy(template, path)
    t = time.perf_counter()
    report = run_batch(path, names, models, options, **batch)
    seconds = time.perf_counter() - t
    assert not report.failures and len(report.rows) == len(names) * len(models), report.failures
    path.unlink()
    return seconds


def _noop(k: int) -> int:
    return k


def _overhead_dask(client) -> float:
    """Seconds per task of a no-op task's round trip (submit, run, result back)."""
    t = time.perf_counter()
    futures = [client.submit(_noop, k, pure=False) for k in range(OVERHEAD_TASKS)]
    client.gather(futures)
    return (time.perf_counter() - t) / OVERHEAD_TASKS


def _overhead_local() -> float:
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(2) as pool:
        list(pool.map(_noop, range(8)))  # started
        t = time.perf_counter()
        list(pool.map(_noop, range(OVERHEAD_TASKS)))
        return (time.perf_counter() - t) / OVERHEAD_TASKS


def _pool_startup() -> float:
    """Seconds to start a 2-process local pool (its initializer's imports) and run a no-op on each."""
    from brdfdb.jobs.executors import LocalExecutor
    from brdfdb.jobs.fit_batch import worker_init

    t = time.perf_counter()
    with LocalExecutor(2, initializer=worker_init) as ex:
        list(ex.completed([ex.submit(_noop, 0), ex.submit(_noop, 1)]))
    return time.perf_counter() - t


def _bare_work(location: str, names: list[str], start, out) -> None:
    """Fit ``names`` one after another in this process, from ``start`` on; put the seconds."""
    start.wait()
    t = time.perf_counter()
    for name in names:
        fit_task(location, Job(name, tuple(MODELS)), OPTIONS)
    out.put(time.perf_counter() - t)


def _bare_efficiency(template: Path, names: list[str]) -> tuple[float, float]:
    """The machine's own ceiling for this work: the same fits run by one bare process, then by two
    at once (each the whole list; forked, so no imports, no executor, no writer). Returns the
    seconds of one alone and the efficiency of two (one's time over the pair's)."""
    import multiprocessing

    ctx = multiprocessing.get_context("fork")
    fit_task(str(template), Job(names[0], tuple(MODELS)), OPTIONS)  # this process's first-call costs

    def run(n: int) -> float:
        start, out = ctx.Event(), ctx.Queue()
        procs = [ctx.Process(target=_bare_work, args=(str(template), names, start, out)) for _ in range(n)]
        for p in procs:
            p.start()
        start.set()
        times = [out.get() for _ in procs]
        for p in procs:
            p.join()
        return max(times)

    one = min(run(1) for _ in range(REPEATS))
    two = min(run(2) for _ in range(REPEATS))
    return one, one / two


def _task_bytes(template: Path, name: str) -> tuple[int, int, int]:
    """Pickled bytes of one task's arguments (load), of its measurement (send) and of its result."""
    job = Job(name, tuple(MODELS))
    args = len(pickle.dumps((str(template), job, OPTIONS)))
    with Store(template, read_only=True) as s:
        m = s.load(name)
    result = len(pickle.dumps(fit_task(str(template), job, OPTIONS)))
    return args, len(pickle.dumps(m)), result


def _dask_maker(address: str) -> Callable:
    from brdfdb.jobs.dask_executor import DaskExecutor

    return lambda n: DaskExecutor(address)


@contextlib.contextmanager
def _own_cluster(n: int) -> Iterator[tuple[Any, Any, float]]:
    """A fresh LocalCluster of ``n`` workers as `--executor dask` starts it, its client and its
    start-up time."""
    import dask
    from dask.distributed import Client, LocalCluster

    from brdfdb.jobs.dask_executor import own_cluster_config

    t = time.perf_counter()
    with dask.config.set(own_cluster_config()), LocalCluster(
            n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
            silence_logs=40) as cluster, Client(cluster) as client:
        yield cluster, client, time.perf_counter() - t


def _label(n: int) -> str:
    return f"dask, {n} worker{'s' * (n > 1)}"


def _dask_round(template: Path, tmp: Path, names: list[str], n: int, k: int, rows: dict[str, list[float]],
                startup: dict[int, float], extras: dict[str, float]) -> None:
    """One timed corpus fit on a fresh LocalCluster of ``n`` workers, after a warm-up of each
    worker's first fits (imports); the first round also times the scattered transfer and the
    no-op overhead on 2 workers."""
    with _own_cluster(n) as (cluster, client, startup[n]):
        make = _dask_maker(cluster.scheduler_address)
        _timed(template, tmp, f"warm{n}", names[:2 * n], executor=make)
        rows.setdefault(f"{_label(n)}, load on worker", []).append(
            _timed(template, tmp, f"d{n}-{k}", names, executor=make))
        if n == 2 and k == 0:
            extras["dask, 2 workers, scatter"] = _timed(template, tmp, "d2s", names, transfer="send",
                                                        executor=make)
            extras["dask overhead"] = _overhead_dask(client)


def _default_fit_round(template: Path, tmp: Path, names: list[str], n: int, k: int,
                       rows: dict[str, list[float]]) -> None:
    """The default fit of ``names`` on a fresh LocalCluster of ``n`` workers (of its own: not a
    worker that fitted the MERL grids before), after one warm-up task per worker (the
    posterior's imports)."""
    with _own_cluster(n) as (cluster, _, _):
        make = _dask_maker(cluster.scheduler_address)
        _timed(template, tmp, f"warm-default{n}", names[:n], *DEFAULT_FIT, executor=make)
        rows.setdefault(f"{_label(n)}, default fit", []).append(
            _timed(template, tmp, f"dd{n}-{k}", names, *DEFAULT_FIT, executor=make))


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        template = tmp / "corpus.sqlite"
        names = _corpus(template)
        heavy_template = tmp / "default-fit.sqlite"  # the same first Cornell-sized materials, alone
        heavy = _corpus(heavy_template, DEFAULT_FIT_MATERIALS, 0)
        assert heavy == names[:DEFAULT_FIT_MATERIALS]
        rows: dict[str, list[float]] = {}
        startup: dict[int, float] = {}
        extras: dict[str, float] = {}
        _timed(template, tmp, "warm", names[:2], jobs=1)  # this process's first fits: imports, caches
        for k in range(REPEATS):
            rows.setdefault("local, 1 process", []).append(_timed(template, tmp, f"l1-{k}", names, jobs=1))
            rows.setdefault("local, 2 processes", []).append(_timed(template, tmp, f"l2-{k}", names, jobs=2))
            for n in (1, 2):
                _dask_round(template, tmp, names, n, k, rows, startup, extras)
            for n in (1, 2) if k % 2 == 0 else (2, 1):  # a drift of the machine's speed cancels
                _default_fit_round(heavy_template, tmp, heavy, n, k, rows)
        local_overhead = _overhead_local()
        pool_start = _pool_startup()
        args, measurement, result = _task_bytes(template, names[0])
        bare_names = names[:: max(1, len(names) // BARE_TASKS)]  # Cornell-sized and MERL-grid alike
        bare_one, bare_eff = _bare_efficiency(template, bare_names)
    _print(rows, extras, startup, local_overhead, pool_start, (args, measurement, result),
           (len(bare_names), bare_one, bare_eff))


def _print(rows: dict[str, list[float]], extras: dict[str, float], startup: dict[int, float],
           local_overhead: float, pool_start: float, sizes: tuple[int, int, int],
           bare: tuple[int, float, float]) -> None:
    best = {label: min(times) for label, times in rows.items()}
    n_materials = MATERIALS + MERL_MATERIALS
    print(f"scaling: load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores at the end; best of "
          f"{REPEATS} rounds each; the local pool's times include starting its workers")
    print(f"scaling: {MATERIALS} Cornell-sized materials ({PAIRS:,} RGB pairs) and {MERL_MATERIALS} "
          f"MERL-grid materials x {len(MODELS)} models, no posterior; one task = one material")
    light = {label: t for label, t in best.items() if not label.endswith("default fit")}
    for label, seconds in [*light.items(), ("dask, 2 workers, scatter (first round)",
                                            extras["dask, 2 workers, scatter"])]:
        runs = " / ".join(f"{t:.2f}" for t in rows.get(label, []))
        print(f"  {label:38s} {seconds:7.2f} s  ({seconds / n_materials * 1e3:6.0f} ms per material)"
              + (f"  rounds: {runs} s" if len(rows.get(label, [])) > 1 else ""))
    for kind, one, two in (("local", "local, 1 process", "local, 2 processes"),
                           ("dask", "dask, 1 worker, load on worker", "dask, 2 workers, load on worker")):
        each = [a / (2 * b) for a, b in zip(rows[one], rows[two], strict=True)]
        rounds = " / ".join(f"{e:.0%}" for e in each)
        print(f"  parallel efficiency on 2 {kind} workers: {np.median(each):.0%}, the median of the rounds' "
              f"({rounds}); best against best {best[one] / (2 * best[two]):.0%} "
              f"(speed-up {best[one] / best[two]:.2f}x)")
    _print_default_fit(rows)
    n_bare, bare_one, bare_eff = bare
    print(f"  ceiling of this machine: the same fits ({n_bare} materials, {bare_one:.2f} s alone) "
          f"in two bare processes at once: efficiency {bare_eff:.0%} (no executor, writer or imports)")
    fits_only = best["local, 2 processes"] - pool_start
    print(f"  local, 2 processes without the pool's start-up ({pool_start:.1f} s): {fits_only:.2f} s, "
          f"efficiency {best['local, 1 process'] / (2 * fits_only):.0%}")
    print(f"  LocalCluster start-up: 1 worker {startup[1]:.1f} s, 2 workers {startup[2]:.1f} s "
          "(not in the times)")
    print(f"  overhead per task (no-op round trip): dask {extras['dask overhead'] * 1e3:.2f} ms, "
          f"local pool {local_overhead * 1e3:.2f} ms")
    args, measurement, result = sizes
    print(f"  bytes per task: arguments {args:,} B (load on worker), measurement {measurement:,} B "
          f"(scatter), result {result:,} B (records and arrays back to the writer)")


def _print_default_fit(rows: dict[str, list[float]]) -> None:
    """The Dask figures of the default fit: its times, and its efficiency as the light fit's."""
    one, two = rows["dask, 1 worker, default fit"], rows["dask, 2 workers, default fit"]
    each = [a / (2 * b) for a, b in zip(one, two, strict=True)]
    print(f"  default fit (`brdfdb fit --all`: {len(DEFAULT_FIT[0])} models and the posterior) of "
          f"{DEFAULT_FIT_MATERIALS} Cornell-sized materials on Dask: 1 worker {min(one):.2f} s "
          f"({min(one) / DEFAULT_FIT_MATERIALS:.2f} s per task), 2 workers {min(two):.2f} s; rounds: "
          + ", ".join(f"{a:.1f}/{b:.1f} s" for a, b in zip(one, two, strict=True)))
    print(f"  parallel efficiency on 2 dask workers, default fit: {np.median(each):.0%}, the median of "
          f"the rounds' ({' / '.join(f'{e:.0%}' for e in each)})")

if __name__ == "__main__":
    main()
