"""Fits over many store materials in worker processes: resumable, interruptible, fault-isolated.

Each job (one material and one model, or one material and all models under ``select``) runs in
a worker process that opens the store, fits and saves each fit in its own transaction, so a
Ctrl-C or a crash loses at most the fits in flight and never half-writes one. A material whose
fit fails is reported; the others continue. Existing fits (same model, metric and bands) are
skipped unless ``refit``.
"""

from __future__ import annotations

import contextlib
import itertools
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from brdfdb.errors import BrdfdbError
from brdfdb.fit.data import parse_band
from brdfdb.fit.fitter import FitOptions, fit
from brdfdb.fit.likelihood import DEFAULT_NOISE
from brdfdb.fit.select import DEFAULT_TOLERANCE, Candidate, annotate
from brdfdb.fit.select import select as select_among
from brdfdb.records import CatalogueEntry, FitRecord, Selection
from brdfdb.workers import die_with_parent as _die_with_parent  # one parent-death rule for every pool
from brdfdb.workers import stop_pool
from brdfdb.workers import watch_parent as _watch_parent  # noqa: F401 (tests run it alone)

#: The registry's aliases (brdfdb.models.ALIASES) or keys ("name:variant") are accepted.
DEFAULT_MODELS = "lambert,phong,blinn-phong,cook-torrance"


def resolve_models(text: str) -> list[str]:
    """Registry keys of a comma-separated list of aliases or keys."""
    from brdfdb.models import get_model

    keys = []
    for item in (t.strip() for t in text.split(",")):
        if item:
            keys.append(get_model(item).key)
    if not keys:
        raise BrdfdbError("--models: no model given")
    return keys


@dataclass(frozen=True)
class Job:
    material: str
    models: tuple[str, ...]  # to fit
    reuse: tuple[str, ...] = ()  # fitted already (same run): taken from the store for --select


@dataclass
class BatchReport:
    rows: list[FitRecord] = field(default_factory=list)  # one per saved fit, its id set
    failures: list[tuple[str, str]] = field(default_factory=list)  # (material, message)
    skipped: list[tuple[str, str]] = field(default_factory=list)  # (material, model)
    selections: dict[str, Selection] = field(default_factory=dict)
    interrupted: bool = False
    terminated: bool = False  # the interrupt was a SIGTERM (exit 143), not a Ctrl-C (130)
    saved_before_interrupt: int = 0  # fits this run saved, counted in the store (interrupted runs)

    @property
    def failed_materials(self) -> list[str]:
        """Each material with a failed fit, once (a material fails once per model)."""
        return list(dict.fromkeys(m for m, _ in self.failures))


def check_options(store_path: str, names: list[str], options: FitOptions, jobs: int,
                  tolerance: float) -> dict[str, str]:
    """Every option checked before any fit starts: a mistake is one error, not one per fit.

    --bands is checked against each named measurement's stored channels (the catalogue, no
    arrays loaded); an unknown name raises the store's "not found" error here too. Spectral
    data that cannot make a colour (too few visible bands) is the material's, not the options'
    fault: when only some named measurements are such, they are returned ({name: reason}) to be
    reported as failed while the others are fitted (one bad material never stops ``fit --all``);
    when all are, that is the one error.
    """
    from brdfdb.fit.optimize import parse_optimizer
    from brdfdb.store import Store

    parse_optimizer(options.optimizer)
    if jobs < 1:
        raise BrdfdbError(f"--jobs must be at least 1, got {jobs}")
    if not (tolerance >= 0.0):  # also refuses NaN
        raise BrdfdbError(f"--tolerance must be a share >= 0 (0.05 is 5%), got {tolerance}")
    if options.bands is not None and options.bands.strip().lower() != "all":
        for text in options.bands.split(","):
            parse_band(text)  # a malformed --bands is one error whatever the materials
    refused: dict[str, str] = {}
    first: BrdfdbError | None = None
    with Store(store_path) as store:
        summaries = {s.name: s for s in store.summaries()}
        for name in names:
            if name not in summaries:
                store.summary(name)  # raises "no measurement named ...", with suggestions
            if options.bands is not None:  # an option that does not apply: the user's mistake
                _check_bands(name, summaries[name], options.bands)
                continue
            try:  # data that cannot make a colour: that material's failure
                _check_colour(name, summaries[name])
            except BrdfdbError as exc:
                first = first or exc
                refused[name] = str(exc)
    if first is not None and len(refused) == len(set(names)):
        raise first
    return refused


def _check_colour(name: str, summary: CatalogueEntry) -> None:
    """Without --bands a spectral measurement is fitted in colour: it needs bands enough for one."""
    from brdfdb.spectral import require_colour

    if summary.wavelengths_nm is None:
        return
    try:
        require_colour(summary.wavelengths_nm)
    except BrdfdbError as exc:
        raise BrdfdbError(f"{name}: {exc}") from None


def _check_bands(name: str, summary: CatalogueEntry, bands: str) -> None:
    from brdfdb.fit.data import BAND_TOL_NM

    if summary.wavelengths_nm is None:
        raise BrdfdbError(f"{name}: --bands needs spectral data; its channels are "
                          f"{', '.join(summary.channel_names)} (fit it without --bands: "
                          "--bands picks bands of spectral measurements only)")
    if bands.strip().lower() == "all":
        return
    stored = list(summary.wavelengths_nm)
    chosen: set[int] = set()
    for text in bands.split(","):
        want = parse_band(text)
        near = min(range(len(stored)), key=lambda k: abs(stored[k] - want))
        if abs(stored[near] - want) > BAND_TOL_NM:
            raise BrdfdbError(f"{name}: no band at {want:g} nm; its bands are {_band_list(stored)}")
        if near in chosen:
            raise BrdfdbError(f"--bands: {bands.strip()[:60]!r} names a band twice; name each band once")
        chosen.add(near)


def _band_list(wl: list[float]) -> str:
    """``400-700 nm every 10 nm (31 bands)`` for an even spacing, else every band."""
    steps = {round(b - a, 6) for a, b in itertools.pairwise(wl)}
    if len(wl) > 2 and len(steps) == 1:
        return f"{wl[0]:g}-{wl[-1]:g} nm every {steps.pop():g} nm ({len(wl)} bands)"
    return ", ".join(f"{w:g}" for w in wl) + " nm"


def run_job(store_path: str, job: Job, options: FitOptions, select: bool,
            tolerance: float) -> tuple[list[FitRecord], Selection | None]:
    """Worker: fit one material with the job's models, saving each fit as soon as it is done (an
    interrupt loses only the fit in flight); returns the saved records (ids set) and the selection.

    The data is prepared once for all the job's models (angle cut, weights, colour conversion,
    and the geometry the models share). Under ``select`` the choice is made over the new fits and
    the material's earlier fits of the same run (``job.reuse``), and written into every record.
    """
    from brdfdb.fit.data import prepare_data
    from brdfdb.store import Store

    with Store(store_path) as store:
        m, fitted = store.load_identified(job.material)  # each save checks it is still this one
        t = time.perf_counter()
        data = prepare_data(m, options.bands, options.max_theta_deg, options.weighting)
        prepare_s = time.perf_counter() - t
        saved: list[tuple[FitRecord, dict[str, Any] | None]] = []  # record (id set), arrays
        for key in job.models:
            r = fit(data, key, options)
            r.prepare_s = prepare_s
            record, arrays = r.to_record(), r.arrays()
            fit_id = store.save_fit(job.material, record, arrays, replace=True, fitted=fitted)
            saved.append((record.with_id(fit_id), arrays))
        if not select:
            return [rec for rec, _ in saved], None
        earlier = [f for f in store.fits(job.material) if f.model in job.reuse and _same_run(f, options)]
        saved += [(f, None) for f in earlier]
        selection = select_among([Candidate.from_record(rec) for rec, _ in saved], tolerance)
        rows = []
        for rec, arrays in saved:
            rec = annotate(rec, selection)
            fit_id = store.save_fit(job.material, rec, store.fit_arrays(rec.id) if arrays is None else arrays,
                                    replace=True, fitted=fitted)
            rows.append(rec.with_id(fit_id))
    return rows, selection




def _worker_init(parent: int | None) -> None:
    """Worker initialiser: the worker dies with its parent (:func:`_die_with_parent`); Ctrl-C and
    SIGTERM are the parent's to handle (it stops the workers); and the imports every fit needs
    are done here, so that no fit's timing carries them."""
    import importlib

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    _die_with_parent(parent)

    # emcee (via uncertainty) and colour-science (spectral-to-RGB) take seconds to import
    for name in ("brdfdb.fit.uncertainty", "brdfdb.models", "brdfdb.store", "colour"):
        with contextlib.suppress(ImportError):
            importlib.import_module(name)


@contextlib.contextmanager
def _sigterm_as_interrupt(report: BatchReport) -> Iterator[None]:
    """SIGTERM (``kill``, a service manager, a job scheduler) stops the run like Ctrl-C does:
    finished fits kept, the count reported; ``report.terminated`` tells the exit status."""
    if threading.current_thread() is not threading.main_thread():
        yield  # signal handlers can only be set from the main thread
        return

    def on_term(signum: int, frame: object) -> None:
        report.terminated = True
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, on_term)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def plan(store_path: str, names: list[str], models: list[str], options: FitOptions, refit: bool,
         select: bool) -> tuple[list[Job], list[tuple[str, str]]]:
    """Jobs to run and (material, model) pairs skipped because they are fitted already."""
    from brdfdb.store import Store

    jobs, skipped = [], []
    with Store(store_path) as store:
        known = set(store.names())
        for name in names:
            if name not in known:
                store.load(name)  # raises the store's "not found" error, with suggestions
            done = set() if refit else {f.model for f in store.fits(name) if _same_run(f, options)}
            todo = [k for k in models if k not in done]
            skipped += [(name, k) for k in models if k in done]
            if select and todo:
                jobs.append(Job(name, tuple(todo), tuple(k for k in models if k in done)))
            else:
                jobs += [Job(name, (k,)) for k in todo]
    return jobs, skipped


def _same_run(record: FitRecord, options: FitOptions) -> bool:
    # another --noise is another posterior (records from before the option count as the default)
    return (record.metric == options.metric and record.bands_option == options.bands
            and (record.noise_option or DEFAULT_NOISE) == options.noise)


def run_batch(store_path: str | Path, names: list[str], models: list[str], options: FitOptions,
              jobs: int = 1, refit: bool = False, select: bool = False,
              tolerance: float = DEFAULT_TOLERANCE,
              on_done: Callable[[Job, int], None] | None = None,
              on_plan: Callable[[int], None] | None = None) -> BatchReport:
    """Run the fits; ``on_plan(total_jobs)`` once the jobs are known and ``on_done(job,
    total_jobs)`` as each job ends (for a progress bar).

    The options are checked first (:func:`check_options`). An interrupted run (Ctrl-C or
    SIGTERM) reports how many fits it saved: each is kept, and running the same batch again
    skips them.
    """
    store_path = str(store_path)
    refused = check_options(store_path, names, options, jobs, tolerance)
    names = [n for n in names if n not in refused]
    todo, skipped = plan(store_path, names, models, options, refit, select)
    report = BatchReport(skipped=skipped, failures=list(refused.items()))
    if on_plan:
        on_plan(len(todo))
    before = _fit_ids(store_path, names)
    with _sigterm_as_interrupt(report):
        _run(store_path, todo, options, jobs, select, tolerance, report, on_done)
    if report.interrupted:
        report.saved_before_interrupt = len(_fit_ids(store_path, names) - before)
    return report


def _fit_ids(store_path: str, names: list[str]) -> set[int]:
    from brdfdb.store import Store

    with Store(store_path) as store:
        return {int(f.id) for name in names for f in store.fits(name) if f.id is not None}


def _run(store_path: str, todo: list[Job], options: FitOptions, jobs: int, select: bool, tolerance: float,
         report: BatchReport, on_done: Callable[[Job, int], None] | None) -> None:
    workers = min(jobs, max(len(todo), 1), os.cpu_count() or 1)
    if workers == 1:
        _run_serial(store_path, todo, options, select, tolerance, report, on_done)
        return
    context = multiprocessing.get_context()
    # a forked worker's parent is this process; under spawn or forkserver it may be another
    parent = os.getpid() if context.get_start_method() == "fork" else None
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_worker_init,
                               initargs=(parent,))
    futures: dict[Future, Job] = {pool.submit(run_job, store_path, j, options, select, tolerance): j
                                  for j in todo}
    try:
        pending = set(futures)
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                _collect(futures[fut], fut, report)
                if on_done:
                    on_done(futures[fut], len(todo))
    except KeyboardInterrupt:
        report.interrupted = True
        _stop_workers(pool)
        return
    pool.shutdown()


def _stop_workers(pool: ProcessPoolExecutor) -> None:
    """Cancel queued jobs and end the workers now: a fit in flight is lost whole (each fit is
    saved in one transaction, so nothing half-written stays), every saved fit is kept.

    SIGKILL (the workers ignore SIGTERM, which is the parent's), and a wait until each is gone:
    the count of saved fits is taken after, so no worker commits behind it.
    """
    stop_pool(pool)


def _run_serial(store_path: str, todo: list[Job], options: FitOptions, select: bool, tolerance: float,
                report: BatchReport, on_done: Callable[[Job, int], None] | None) -> None:
    try:
        for job in todo:
            try:
                rows, sel = run_job(store_path, job, options, select, tolerance)
                report.rows += rows
                if sel:
                    report.selections[job.material] = sel
            except BrdfdbError as exc:
                report.failures.append((job.material, str(exc)))
            except Exception as exc:  # a bug in one fit must not stop the batch; it is reported
                report.failures.append((job.material, f"{type(exc).__name__}: {exc}"))
            if on_done:
                on_done(job, len(todo))
    except KeyboardInterrupt:
        report.interrupted = True


def _collect(job: Job, fut: Future, report: BatchReport) -> None:
    try:
        rows, sel = fut.result()
    except BrdfdbError as exc:
        report.failures.append((job.material, str(exc)))
        return
    except Exception as exc:  # reported, the batch goes on
        report.failures.append((job.material, f"{type(exc).__name__}: {exc}"))
        return
    report.rows += rows
    if sel:
        report.selections[job.material] = sel


