"""Where batch tasks run: one interface, and the implementations behind ``--executor``.

A task is a picklable function and its arguments (for the fit batch: one material and its model
set); its result comes back to the parent, where one writer stores it. An executor submits
tasks, yields them as they complete, and on an interrupt cancels what is queued and stops its
workers at once (what completed stays completed). ``local`` runs a process pool on this machine
(one process: in this process, no pool); ``dask`` runs a ``dask.distributed`` cluster
(:mod:`brdfdb.jobs.dask_executor`).
"""

from __future__ import annotations

import multiprocessing
import os
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any

from brdfdb.workers import stop_pool

EXECUTORS = ("local", "dask")


class Executor(ABC):
    """Runs tasks; a context manager that shuts down on success and cancels on an exception."""

    #: Tasks that run at once.
    workers: int = 1

    @abstractmethod
    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        """Queue ``fn(*args)``; returns a handle (a future) for :meth:`completed`."""

    @abstractmethod
    def completed(self, handles: Iterable[Any]) -> Iterator[tuple[Any, Any, BaseException | None]]:
        """(handle, result, None) or (handle, None, exception) as each task ends, in finishing order."""

    def put(self, value: Any) -> Any:
        """``value`` made ready to pass to tasks: itself here (it travels pickled with each task);
        an executor with its own data movement (Dask's scatter) sends it to the workers once."""
        return value

    @abstractmethod
    def cancel(self) -> None:
        """Drop queued tasks and stop running ones now (on Ctrl-C, SIGTERM)."""

    @abstractmethod
    def shutdown(self) -> None:
        """Release the workers once every task has completed."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: object) -> None:
        if kind is None:
            self.shutdown()
        else:
            self.cancel()


class InProcessExecutor(Executor):
    """One worker, this process: each task runs when :meth:`completed` reaches it (no pool, so an
    interrupt stops the task in flight and nothing else is left)."""

    def __init__(self) -> None:
        self._queued: dict[Future, tuple[Callable[..., Any], tuple[Any, ...]]] = {}

    def submit(self, fn: Callable[..., Any], *args: Any) -> Future:
        fut: Future = Future()
        self._queued[fut] = (fn, args)
        return fut

    def completed(self, handles: Iterable[Any]) -> Iterator[tuple[Any, Any, BaseException | None]]:
        for fut in handles:
            fn, args = self._queued.pop(fut)
            try:
                result = fn(*args)
            except Exception as exc:  # the task's failure is its result; the batch goes on
                yield fut, None, exc
                continue
            yield fut, result, None

    def cancel(self) -> None:
        self._queued.clear()

    def shutdown(self) -> None:
        self._queued.clear()


class LocalExecutor(Executor):
    """A process pool on this machine whose workers die with their parent (:mod:`brdfdb.workers`).

    ``start``: the multiprocessing start method (None: the platform's default; the report uses
    spawn, as forked VTK or matplotlib state is not safe in a child). ``initializer(parent, *args)``
    runs in each worker, ``parent`` being this process's id where the worker is its child for
    certain (fork, spawn), else None. ``stop_grace_s``: None SIGKILLs workers on :meth:`cancel`;
    a number lets them handle a SIGTERM first for that long.
    """

    def __init__(self, workers: int, initializer: Callable[..., None] | None = None,
                 initargs: tuple[Any, ...] = (), start: str | None = None,
                 stop_grace_s: float | None = None) -> None:
        context = multiprocessing.get_context(start)
        parent = os.getpid() if context.get_start_method() in ("fork", "spawn") else None
        self.workers = workers
        self._grace = stop_grace_s
        self._submitted: set[Future] = set()
        self._pool = ProcessPoolExecutor(max_workers=workers, mp_context=context,
                                         initializer=initializer, initargs=(parent, *initargs))

    def submit(self, fn: Callable[..., Any], *args: Any) -> Future:
        fut = self._pool.submit(fn, *args)
        self._submitted.add(fut)
        fut.add_done_callback(self._submitted.discard)
        return fut

    def completed(self, handles: Iterable[Any]) -> Iterator[tuple[Any, Any, BaseException | None]]:
        pending = set(handles)
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                exc = fut.exception()
                yield fut, None if exc else fut.result(), exc

    def cancel(self) -> None:
        # Cancel the queued tasks here first: the pool cancels them from its manager thread, and a
        # worker killed before that thread runs would mark them failed (BrokenProcessPool) instead.
        for fut in list(self._submitted):
            fut.cancel()
        stop_pool(self._pool, self._grace)

    def shutdown(self) -> None:
        self._pool.shutdown()


def local_executor(workers: int, **pool: Any) -> Executor:
    """``workers`` processes; one runs the tasks in this process."""
    return InProcessExecutor() if workers <= 1 else LocalExecutor(workers, **pool)
