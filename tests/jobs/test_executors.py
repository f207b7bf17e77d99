"""The executor interface: every implementation runs each task once, yields results and
failures as tasks complete, and keeps what completed when the rest is cancelled."""

from __future__ import annotations

import os
import time

import pytest

from brdfdb.jobs.executors import InProcessExecutor, LocalExecutor, local_executor


def _square(x: int) -> int:
    return x * x


def _fail_on(x: int, bad: int) -> int:
    if x == bad:
        raise ValueError(f"task {x} failed")
    return x


def _pid(_: int) -> int:
    time.sleep(0.05)
    return os.getpid()


def _init(parent: int | None) -> None:
    assert parent == os.getppid()


@pytest.fixture(params=["in-process", "pool"])
def make(request):
    if request.param == "in-process":
        return InProcessExecutor
    return lambda: LocalExecutor(2, initializer=_init)


def test_every_task_once(make) -> None:
    with make() as ex:
        handles = {ex.submit(_square, k): k for k in range(12)}
        got = {handles[h]: r for h, r, exc in ex.completed(list(handles)) if exc is None}
    assert got == {k: k * k for k in range(12)}


def test_a_failing_task_is_its_own_result(make) -> None:
    with make() as ex:
        handles = {ex.submit(_fail_on, k, 3): k for k in range(6)}
        results = {handles[h]: (r, exc) for h, r, exc in ex.completed(list(handles))}
    assert {k for k, (_, exc) in results.items() if exc is not None} == {3}
    assert str(results[3][1]) == "task 3 failed"
    assert [results[k][0] for k in (0, 1, 2, 4, 5)] == [0, 1, 2, 4, 5]


def test_local_pool_runs_in_other_processes() -> None:
    with LocalExecutor(2, initializer=_init) as ex:
        handles = [ex.submit(_pid, k) for k in range(6)]
        pids = {r for _, r, _ in ex.completed(handles)}
    assert os.getpid() not in pids and 1 <= len(pids) <= 2


def test_cancel_keeps_what_completed_and_stops_the_workers() -> None:
    ex = LocalExecutor(2, initializer=_init)
    handles = [ex.submit(_pid, k) for k in range(40)]
    first = next(iter(ex.completed(handles)))
    procs = list(ex._pool._processes.values())
    ex.cancel()
    assert first[2] is None and first[1] != os.getpid()
    assert all(not p.is_alive() for p in procs)
    assert sum(h.cancelled() for h in handles) > 0


def test_one_worker_runs_here() -> None:
    assert isinstance(local_executor(1), InProcessExecutor)
    with local_executor(1) as ex:
        handles = [ex.submit(_pid, 0)]
        assert [r for _, r, _ in ex.completed(handles)] == [os.getpid()]
