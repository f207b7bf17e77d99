"""The ``dask`` executor: batch tasks on a ``dask.distributed`` cluster, behind the same
interface as the local pool (:class:`brdfdb.jobs.executors.Executor`).

``scheduler`` given (``tcp://HOST:8786``): an existing cluster is used and left running. None:
a ``LocalCluster`` of worker processes sized to this machine is started, its dashboard address
announced, and closed with the executor. Each task is submitted with ``retries=1`` (a task lost
with its worker runs once more on another) and ``pure=False`` (two tasks with equal arguments
are two runs). Results come back to this process, where the one writer stores them, so a task
that ran twice is still saved once (the store's natural key).
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Iterable, Iterator
from typing import Any

import dask
from distributed.diagnostics.plugin import WorkerPlugin

from brdfdb.errors import BrdfdbError
from brdfdb.jobs.executors import Executor

#: Retries of a task whose worker was lost (or that raised): once, on another worker.
RETRIES = 1
#: Dask settings of the LocalCluster brdfdb starts (a user's own cluster keeps its settings: the
#: same keys in its Dask configuration, docs/scaling.md). Without the statistical profiler, which
#: samples every thread's stack every 10 ms under the GIL: it took 5-10% of each fit's time on
#: this project's 2-core machine (the dashboard's Profile tab stays empty). The monitors poll
#: less often: the event-loop health tick (20 ms by default; a blocked loop is still reported
#: after 3 s), the system monitor behind the dashboard's resource plots (500 ms) and each
#: worker's memory check for its spill, pause and terminate thresholds (100 ms; new data is
#: still checked as it arrives). On the 2-core machine their polling took 4% of a core in the
#: main process (scheduler and nannies) and 2% in each worker while idle (1% and 0.7% now), and a
#: 104-material batch on 2 workers took 6.0-6.3 s instead of 7.2-7.6 s. The scheduler queues the
#: tasks and hands each single-threaded worker one at a time (worker-saturation 1.0; Dask's 1.1
#: rounds up to two per worker, and at a batch's end one worker could then sit idle while its
#: second task waited behind the other's: up to a whole task, seconds for the default fit; 12
#: default fits on 2 workers took 32.3-34.9 s against 33.5-37.1 s). So there is nothing for work
#: stealing to rebalance, and it is off: its 100 ms balancing pass and per-task bookkeeping cost
#: the command's process 5 ms of CPU a second while idle and more under load, taken from the
#: fits' cores. A lost worker's tasks are still rescheduled (retries).
OWN_CLUSTER_CONFIG: dict[str, object] = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "200ms",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "500ms",
    "distributed.scheduler.worker-saturation": 1.0,
    "distributed.scheduler.work-stealing": False,
}


def own_cluster_config() -> dict[str, object]:
    """:data:`OWN_CLUSTER_CONFIG`, and the workers' environment without Dask's fixed
    ``MALLOC_TRIM_THRESHOLD_``: a fixed threshold turns off glibc's adaptive mmap threshold, so
    every large numpy temporary of a fit is a fresh mapping, page-faulted in again each time."""
    environ = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}))
    environ.pop("MALLOC_TRIM_THRESHOLD_", None)
    return {**OWN_CLUSTER_CONFIG, "distributed.nanny.pre-spawn-environ": environ}


class ClosingHeartbeatFilter(logging.Filter):
    """Drops the worker's "Failed to communicate with scheduler during heartbeat" record once
    the worker is closing: Dask's own close shuts the worker's connections while a heartbeat may
    be in flight (dask/distributed#7105), and the traceback it logs then, on every Ctrl-C or
    batch end that meets one, is no failure. A running worker's failed heartbeat still shows."""

    def __init__(self, worker: Any) -> None:
        super().__init__()
        self._worker = worker

    def filter(self, record: logging.LogRecord) -> bool:
        from distributed.core import Status

        closing = self._worker.status in (Status.closing, Status.closing_gracefully, Status.closed)
        return not (closing and record.getMessage().startswith("Failed to communicate with scheduler"))


class OwnWorkers(WorkerPlugin):
    """Worker plugin of the LocalCluster this process starts: its worker processes are this
    process's children, so, as the local pool's, they leave Ctrl-C to this process (a terminal
    sends it to the whole process group) and die with it, however it ends. Their close logs no
    heartbeat traceback (:class:`ClosingHeartbeatFilter`, left in place: the plugin's teardown
    runs early in the worker's close, before the race)."""

    name = "brdfdb-own-workers"

    def setup(self, worker: Any) -> None:
        import contextlib
        import signal

        from brdfdb.workers import die_with_parent

        with contextlib.suppress(ValueError):  # not the process's main thread: Ctrl-C stays as it was
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        die_with_parent(None)
        logging.getLogger("distributed.worker").addFilter(ClosingHeartbeatFilter(worker))


class DaskExecutor(Executor):
    """Tasks on a Dask cluster: an existing scheduler, or a LocalCluster started here."""

    def __init__(self, scheduler: str | None = None, workers: int | None = None,
                 announce: Callable[[str], None] | None = None) -> None:
        from dask.distributed import Client, LocalCluster
        self._cluster = None
        try:
            if scheduler is None:
                n = workers or os.cpu_count() or 1
                with dask.config.set(own_cluster_config()):  # the worker processes take it with them
                    self._cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                                 dashboard_address=":0", silence_logs=40)
                self._client = Client(self._cluster)
                self._client.register_plugin(OwnWorkers())
            else:
                self._client = Client(scheduler, timeout="10s")
        except (OSError, ValueError, TypeError) as exc:  # unreachable, or not an address
            self._close_cluster()
            raise BrdfdbError(f"--scheduler {scheduler}: cannot reach the Dask scheduler ({exc}); "
                              "expected tcp://HOST:PORT of a running 'dask scheduler'") from None
        self.workers = max(1, len(self._client.scheduler_info().get("workers", {})))
        self.dashboard = self._client.dashboard_link
        if announce is not None:
            announce(f"Dask dashboard: {self.dashboard} ({self.workers} workers)")

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        return self._client.submit(fn, *args, pure=False, retries=RETRIES)

    def put(self, value: Any) -> Any:
        """``value`` scattered to one worker (moved on if a task elsewhere needs it); pass the
        returned future as a task argument, which the worker turns back into the value."""
        return self._client.scatter(value, broadcast=False, hash=False)

    def completed(self, handles: Iterable[Any]) -> Iterator[tuple[Any, Any, BaseException | None]]:
        from dask.distributed import as_completed

        for fut in as_completed(list(handles)):
            try:
                result = fut.result()
            except Exception as exc:  # the task's failure (after its retry) is its result
                yield fut, None, exc
                continue
            yield fut, result, None

    def cancel(self) -> None:
        """Drop every task of this client; an own LocalCluster is closed, its workers with it."""
        try:
            self._client.cancel(list(self._client.futures.values()), force=True)
        finally:
            self._close()

    def shutdown(self) -> None:
        self._close()

    def _close(self) -> None:
        try:
            self._client.close()
        finally:
            self._close_cluster()

    def _close_cluster(self) -> None:
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None
