"""``--executor`` and ``--scheduler`` of the batch commands (fit, report), read the same way."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from brdfdb.cli.common import console, safe_text
from brdfdb.errors import BrdfdbError


def dask_maker(kind: str, scheduler: str | None, jobs: int | None) -> Callable[[int], Any] | None:
    """None for the local pool (the job's default), else a maker of the Dask executor: the
    scheduler at ``scheduler``, or a LocalCluster of ``jobs`` workers (default one per core)
    whose dashboard address is printed."""
    if kind == "local":
        if scheduler is not None:
            raise BrdfdbError("--scheduler needs --executor dask")
        return None

    def make(n_tasks: int) -> Any:
        from brdfdb.jobs.dask_executor import DaskExecutor

        return DaskExecutor(scheduler, workers=jobs if jobs and jobs > 1 else None,
                            announce=lambda text: console.print(safe_text(text)))

    return make
