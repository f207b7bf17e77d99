"""The report job: load each material from the store and build its page on an executor.

Page workers load their own material, through :func:`brdfdb.jobs.stores.open_store` (read-only;
WAL readers never block a writer), rather than receive it from this process: a MERL-grid
measurement is over 100 MB of arrays, so loading every material here and sending each to a
worker would hold the whole store in this process and copy it once more per worker. The worker
gets a name and a page file; :mod:`brdfdb.reports.site` gets the loaded values and writes files.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable
from pathlib import Path
from typing import Any

from brdfdb.errors import BrdfdbError
from brdfdb.jobs.executors import Executor, local_executor
from brdfdb.jobs.stores import open_store
from brdfdb.models import get_model
from brdfdb.reports.data import FitView, Material
from brdfdb.reports.site import EXPORT_SUFFIX, SiteResult, build_page, finish_site, start_site
from brdfdb.safeio import remove_live_stages
from brdfdb.store import Store
from brdfdb.workers import die_with_parent

#: ``progress(done, total, name)``: called as each material page is finished.
Progress = Callable[[int, int, str], None]


def worker_init(parent: int | None) -> None:
    """A page worker: Ctrl-C is the parent's to handle; SIGTERM (from the parent stopping it, or
    from the kernel when the parent dies) removes its staging folders and ends it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _worker_terminated)
    die_with_parent(parent, signal.SIGTERM)


def _worker_terminated(signum: int, frame: object) -> None:
    remove_live_stages()
    os._exit(128 + signum)


#: How long stopped workers get to remove their staging folders before they are killed (s).
STOP_GRACE_S = 30.0

def load_material(store: Store, name: str) -> Material:
    """A material with its fits (arrays decoded); fits of unknown models are skipped."""
    fits = []
    for rec in store.fits(name):
        try:
            model = get_model(rec.model)
        except BrdfdbError:  # a model removed from the registry: nothing to evaluate
            continue
        arrays = store.fit_arrays(int(rec.id))
        fits.append(FitView(id=int(rec.id), record=rec, model=model,
                            trace=arrays.get("trace"), chain=arrays.get("chain")))
    return Material(name=name, summary=store.summary(name), metadata=store.metadata(name),
                    measurement=store.load(name), fits=fits)


def build_report(location: str | Path, names: list[str], out: Path, progress: Progress | None = None,
                 jobs: int | None = None, exports: bool = False,
                 executor: Callable[[int], Executor] | None = None) -> SiteResult:
    """Write the report for ``names`` into ``out`` (created; existing report files replaced).

    Material pages are independent: ``jobs`` worker processes build them (default: one per
    core, at most one per material), or ``executor(n_pages)``. ``exports`` also writes every
    renderer export of each material (slow where a target needs a GGX refit) and links them.
    Ctrl-C (or SIGTERM raised as KeyboardInterrupt) stops the workers, which remove their
    staging folders, and propagates.
    """
    site = start_site(names, out, str(location))
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(names)))
    make = executor or (lambda n: local_executor(jobs, initializer=worker_init, start="spawn",
                                                 stop_grace_s=STOP_GRACE_S))
    tasks = [(str(location), name, page, str(out), exports)
             for name, page in zip(names, site.pages, strict=True)]
    results: list[dict[str, Any] | str | None] = [None] * len(tasks)
    with make(len(tasks)) as ex:
        handles = {ex.submit(page_task, *task): k for k, task in enumerate(tasks)}
        for done, (handle, result, exc) in enumerate(ex.completed(list(handles)), start=1):
            k = handles[handle]
            results[k] = result if exc is None else _reason(exc)
            if progress:
                progress(done, len(tasks), names[k])
    return finish_site(site, [r if r is not None else "not built" for r in results])


def page_task(location: str, name: str, page: str, out: str, exports: bool = False) -> dict[str, Any] | str:
    """Worker: one material's page; its index row, or the one-line reason it could not be built."""
    try:
        with open_store(location, read_only=True) as store:
            mat = load_material(store, name)
            links = _exporter(store) if exports else None
            return build_page(mat, page, out, links)
    except Exception as exc:  # one material that cannot be shown must not stop the others' pages
        return _reason(exc)


def _reason(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text if isinstance(exc, BrdfdbError) else f"{type(exc).__name__}: {text}"


def _exporter(store: Store) -> Callable[[Material, Path, str], list[tuple[str, list[Path], str]]]:
    """Every export target of a material's default fit, into a folder (the report's links)."""
    def export_all(mat: Material, folder: Path, stem: str) -> list[tuple[str, list[Path], str]]:
        from brdfdb.export import ExportSession, export_material

        session = ExportSession()  # the GGX refits of one material serve all its targets
        out = []
        for target, suffix in EXPORT_SUFFIX.items():
            try:
                _, paths = export_material(store, mat.name, target, folder / f"{stem}{suffix}",
                                           session=session)
            except BrdfdbError as exc:  # a target that cannot express this fit says why on the page
                out.append((target, [], str(exc)))
                continue
            out.append((target, list(paths), ""))
        return out

    return export_all
