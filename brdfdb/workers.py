"""Worker processes that end with the process that started them, however it ends.

An orphaned worker (its parent SIGKILLed, or crashed) would go on with its job (fitting and
saving, writing report pages), then wait forever for the next one. Used by ``fit --jobs`` and
``report --jobs``.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import threading
import time
from typing import Any

#: prctl(2) option: the signal the kernel sends this process when its parent dies (Linux).
PR_SET_PDEATHSIG = 1
#: How often a worker looks whether its parent is still there, where prctl is missing (s).
PARENT_POLL_S = 0.5


def die_with_parent(parent: int | None, signum: int = signal.SIGKILL) -> None:
    """End this worker when the parent process ends, however it ends (SIGKILL included).

    Linux: the kernel sends ``signum`` on the parent's death (prctl PR_SET_PDEATHSIG): SIGKILL
    ends it at once; SIGTERM lets a handler the worker set clean up first. Elsewhere, and in case
    prctl fails, a thread sends the same signal once its parent process id changes (the orphan is
    adopted). ``parent`` is the starting process's id: if the parent is gone already, prctl came
    too late.
    """
    with contextlib.suppress(OSError, AttributeError, TypeError):  # no libc prctl: the thread only
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, int(signum), 0, 0, 0)
    start = os.getppid()
    if parent is not None and start != parent:
        os._exit(1)
    threading.Thread(target=watch_parent, args=(start, signum), name="brdfdb-parent-watch",
                     daemon=True).start()


def watch_parent(start: int, signum: int = signal.SIGKILL) -> None:
    """Wait until this process's parent is no longer ``start``, then end this process with
    ``signum`` (its handler, if any, runs), and for certain shortly after."""
    while os.getppid() == start:
        time.sleep(PARENT_POLL_S)
    with contextlib.suppress(OSError):
        os.kill(os.getpid(), signum)
    time.sleep(10 * PARENT_POLL_S)  # a handler's clean-up; then no handler keeps the orphan
    os._exit(1)


def stop_pool(pool: Any, grace_s: float | None = None) -> None:
    """Cancel a process pool's queued jobs and end its workers now, waiting until each is gone.

    ``grace_s`` None: SIGKILL at once (workers that ignore SIGTERM). Else SIGTERM first, so each
    worker can clean up, and SIGKILL for any still alive after ``grace_s`` seconds.
    """
    processes = list((getattr(pool, "_processes", None) or {}).values())  # no public API for this
    results = getattr(pool, "_result_queue", None)  # shutdown forgets it
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        with contextlib.suppress(Exception):
            if grace_s is None:
                proc.kill()
            else:
                proc.terminate()
    for proc in processes:
        with contextlib.suppress(Exception):
            proc.join(grace_s)
            if proc.is_alive():
                proc.kill()
                proc.join()  # bounded: SIGKILL cannot be caught or ignored
            wait_reaped(proc)
    release_result_reader(results)


def release_result_reader(results: Any) -> None:
    """Close this process's write end of a pool's result pipe (``results``: the pool's result
    queue), once its workers are gone.

    A worker killed while it wrote a result (a fit record with its chain is megabytes, far over a
    pipe's buffer) leaves part of a message in the pipe. The pool's manager thread then waits for
    the rest forever, and the interpreter's exit waits for that thread: ``kill PID`` of a
    ``fit --jobs 2`` run hung at exit. This process holds the pipe's only other write end, so
    closing it gives that read an end of file, which the thread takes as a broken pool, and ends.
    """
    writer = getattr(results, "_writer", None)  # no public API for this
    with contextlib.suppress(OSError, AttributeError):
        writer.close()


#: How long :func:`wait_reaped` waits for a SIGKILLed worker's exit status to be recorded (s).
REAP_WAIT_S = 10.0


def wait_reaped(proc: Any, timeout_s: float = REAP_WAIT_S) -> None:
    """Wait until ``proc`` reports that it is no longer alive.

    The pool's own manager thread reaps its workers too: when it collects a child's exit status
    first, this thread's ``join`` returns at once and ``is_alive`` reads True until that status is
    recorded, an instant later. A killed worker is gone either way; this makes it so when we return.
    """
    deadline = time.monotonic() + timeout_s
    while proc.is_alive() and time.monotonic() < deadline:
        time.sleep(0.01)
