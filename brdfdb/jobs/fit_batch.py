"""Fits over many stored materials: resumable, interruptible, fault-isolated, one writer.

One task is one material and its model set: a worker loads the measurement (read-only), prepares
its data once and fits every model (:func:`fit_task`, pure computation past the load); the
records come back to this process, where one writer saves each in its own transaction, checked
against the measurement they were made from. A Ctrl-C or a lost worker costs the materials in
flight, never a half-written fit; a material whose fit fails is reported and the others go on.
Fits stored already (same model, metric, bands and run options) are skipped unless ``refit``,
and a fit saved twice (a retried task) is saved once (the store's natural key).
"""

from __future__ import annotations

import contextlib
import itertools
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from brdfdb.errors import BrdfdbError
from brdfdb.evaluation.data import parse_band
from brdfdb.evaluation.select import DEFAULT_TOLERANCE, Candidate, annotate
from brdfdb.evaluation.select import select as select_among
from brdfdb.fit import fit
from brdfdb.fit.fitter import FitOptions
from brdfdb.fit.likelihood import DEFAULT_NOISE
from brdfdb.jobs.executors import Executor, local_executor
from brdfdb.jobs.interrupts import sigterm_as_interrupt
from brdfdb.jobs.stores import open_store
from brdfdb.records import CatalogueEntry, FitRecord, Selection
from brdfdb.store import Identity, Store
from brdfdb.workers import die_with_parent

#: How a task gets its measurement: read by the worker from the store, or sent by this process.
TRANSFERS = ("load", "send")
#: The registry's aliases (brdfdb.models.ALIASES) or keys ("name:variant") are accepted.
DEFAULT_MODELS = "lambert,phong,blinn-phong,cook-torrance"


@dataclass(frozen=True)
class Job:
    """One task: a material and the models to fit to it."""

    material: str
    models: tuple[str, ...]  # to fit
    reuse: tuple[str, ...] = ()  # fitted already (an earlier run): taken from the store for --select


@dataclass
class JobResult:
    """What a task sends back: the fits (record, arrays), the models that failed and why."""

    material: str
    fitted: Identity  # the stored measurement the fits were made from
    fits: list[tuple[FitRecord, dict[str, np.ndarray]]] = field(default_factory=list)
    failures: list[tuple[str, str]] = field(default_factory=list)  # (model, message)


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


# -- checks and plan (before any fit) -----------------------------------------------------------
def check_options(store: Store, names: list[str], options: FitOptions, tolerance: float) -> dict[str, str]:
    """Every option checked before any fit starts: a mistake is one error, not one per fit.

    --bands is checked against each named measurement's stored channels (the catalogue, no
    arrays loaded); an unknown name raises the store's "not found" error here too. Spectral
    data that cannot make a colour (too few visible bands) is the material's, not the options'
    fault: when only some named measurements are such, they are returned ({name: reason}) to be
    reported as failed while the others are fitted (one bad material never stops ``fit --all``);
    when all are, that is the one error.
    """
    from brdfdb.fit.optimize import parse_optimizer

    parse_optimizer(options.optimizer)
    if not (tolerance >= 0.0):  # also refuses NaN
        raise BrdfdbError(f"--tolerance must be a share >= 0 (0.05 is 5%), got {tolerance}")
    if options.bands is not None and options.bands.strip().lower() != "all":
        for text in options.bands.split(","):
            parse_band(text)  # a malformed --bands is one error whatever the materials
    refused: dict[str, str] = {}
    first: BrdfdbError | None = None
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
    from brdfdb.evaluation.data import BAND_TOL_NM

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


def plan(store: Store, names: list[str], models: list[str], options: FitOptions,
         refit: bool) -> tuple[list[Job], list[tuple[str, str]]]:
    """One job per material with models to fit, and the (material, model) pairs fitted already."""
    jobs, skipped = [], []
    known = set(store.names())
    for name in names:
        if name not in known:
            store.load(name)  # raises the store's "not found" error, with suggestions
        done = set() if refit else {f.model for f in store.fits(name) if same_run(f, options)}
        todo = [k for k in models if k not in done]
        skipped += [(name, k) for k in models if k in done]
        if todo:
            jobs.append(Job(name, tuple(todo), tuple(k for k in models if k in done)))
    return jobs, skipped


def largest_first(store: Store, jobs: list[Job]) -> list[Job]:
    """The jobs ordered by their work, largest first (samples x models): a long task
    started last would leave every other worker idle while it runs (longest processing time first
    keeps the batch within 4/3 of the best schedule, Graham 1969); ties keep their order."""
    samples = {e.name: e.n_samples for e in store.summaries()}
    return sorted(jobs, key=lambda j: -samples.get(j.material, 0) * len(j.models))


def same_run(record: FitRecord, options: FitOptions) -> bool:
    """Whether a stored fit is of a batch with these options (resume skips it)."""
    # another --noise is another posterior (records from before the option count as the default)
    return (record.metric == options.metric and record.bands_option == options.bands
            and (record.noise_option or DEFAULT_NOISE) == options.noise)


# -- the task (in a worker) ---------------------------------------------------------------------
def fit_task(location: str, job: Job, options: FitOptions) -> JobResult:
    """Worker: load one material (read-only) and fit each of the job's models to it."""
    with open_store(location, read_only=True) as store:
        m, fitted = store.load_identified(job.material)
    return fit_models(m, fitted, job, options)


def fit_models(m: Any, fitted: Identity, job: Job, options: FitOptions) -> JobResult:
    """Fit each of the job's models to measurement ``m``; the data is prepared once for all
    (angle cut, weights, colour conversion, and the geometry the models share). A model whose
    fit fails is reported; the others are fitted."""
    from brdfdb.evaluation.data import prepare_data

    out = JobResult(job.material, fitted)
    t = time.perf_counter()
    try:
        data = prepare_data(m, options.bands, options.max_theta_deg, options.weighting)
    except BrdfdbError as exc:  # no usable data: every model's fit fails, each counted
        out.failures += [(key, str(exc)) for key in job.models]
        return out
    prepare_s = time.perf_counter() - t
    for key in job.models:
        try:
            r = fit(data, key, options)
        except BrdfdbError as exc:
            out.failures.append((key, str(exc)))
            continue
        except Exception as exc:  # a bug in one fit must not stop the others; it is reported
            out.failures.append((key, f"{type(exc).__name__}: {exc}"))
            continue
        r.prepare_s = prepare_s
        out.fits.append((r.to_record(), r.arrays()))
    return out


def worker_init(parent: int | None) -> None:
    """Worker initialiser: the worker dies with its parent; Ctrl-C and SIGTERM are the parent's
    to handle (it stops the workers); and the imports every fit needs are done here, so that no
    fit's timing carries them."""
    import importlib

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    die_with_parent(parent)
    # emcee (via uncertainty) and colour-science (spectral-to-RGB) take seconds to import
    for name in ("brdfdb.fit.uncertainty", "brdfdb.models", "brdfdb.store", "colour"):
        with contextlib.suppress(ImportError):
            importlib.import_module(name)


# -- the writer (this process) ------------------------------------------------------------------
def save_result(store: Store, job: Job, result: JobResult, options: FitOptions, select: bool,
                tolerance: float, refit: bool, report: BatchReport) -> None:
    """Save one task's fits (each checked against the data it was made from; a fit stored
    already under its natural key is kept, unless ``refit``), then, under ``select``, choose
    among them and the material's earlier fits of the same run and write the choice into each."""
    report.failures += [(job.material, message) for _, message in result.failures]
    saved: list[tuple[FitRecord, dict[str, np.ndarray] | None]] = []
    for record, arrays in result.fits:
        fit_id = store.save_fit(job.material, record, arrays, keep_same=not refit, fitted=result.fitted)
        saved.append((record.with_id(fit_id), arrays))
    if not select or result.failures:
        report.rows += [rec for rec, _ in saved]
        return
    earlier = [f for f in store.fits(job.material) if f.model in job.reuse and same_run(f, options)]
    saved += [(f, None) for f in earlier]
    selection = select_among([Candidate.from_record(rec) for rec, _ in saved], tolerance)
    for rec, arrays in saved:
        rec = annotate(rec, selection)
        fit_id = store.save_fit(job.material, rec, store.fit_arrays(rec.id) if arrays is None else arrays,
                                fitted=result.fitted)
        report.rows.append(rec.with_id(fit_id))
    report.selections[job.material] = selection


def _save_guarded(store: Store, job: Job, result: JobResult, *args: Any) -> BrdfdbError | None:
    try:
        save_result(store, job, result, *args)
    except BrdfdbError as exc:  # e.g. replaced while it was being fitted: that material's failure
        return exc
    return None


# -- the batch ----------------------------------------------------------------------------------
def run_batch(location: str | Path, names: list[str], models: list[str], options: FitOptions,
              jobs: int = 1, refit: bool = False, select: bool = False,
              tolerance: float = DEFAULT_TOLERANCE,
              on_done: Callable[[Job, int], None] | None = None,
              on_plan: Callable[[int], None] | None = None,
              executor: Callable[[int], Executor] | None = None,
              transfer: str = "load") -> BatchReport:
    """Run the fits; ``on_plan(total_jobs)`` once the jobs (materials) are known and
    ``on_done(job, total_jobs)`` as each ends (for a progress bar).

    ``executor(n_jobs)`` makes the executor (default: :func:`local_executor` with ``jobs``
    processes, at most one per job and per core). ``transfer``: how a task gets its measurement:
    ``load`` (the worker reads it from the store, read-only) or ``send`` (this process reads it
    and hands it to the executor, :meth:`Executor.put`: Dask scatters it to a worker once).
    The options are checked first. An interrupted run (Ctrl-C or SIGTERM) reports how many fits
    it saved: each is kept, and running the same batch again skips them.
    """
    import os

    location = str(location)
    if transfer not in TRANSFERS:
        raise BrdfdbError(f"transfer {transfer!r}: expected one of {', '.join(TRANSFERS)}")
    if jobs < 1:
        raise BrdfdbError(f"--jobs must be at least 1, got {jobs}")
    with open_store(location) as store:
        refused = check_options(store, names, options, tolerance)
        names = [n for n in names if n not in refused]
        todo, skipped = plan(store, names, models, options, refit)
        todo = largest_first(store, todo)
        report = BatchReport(skipped=skipped, failures=list(refused.items()))
        if on_plan:
            on_plan(len(todo))
        before = _fit_ids(store, names)
        workers = min(jobs, max(len(todo), 1), os.cpu_count() or 1)
        make = executor or (lambda n: local_executor(workers, initializer=worker_init))
        with sigterm_as_interrupt() as term:
            try:
                if todo:  # no executor (no cluster) for nothing to do
                    _run(store, location, make(len(todo)), todo, options, select, tolerance, refit,
                         report, on_done, transfer)
            except KeyboardInterrupt:
                report.interrupted = True
        report.terminated = bool(term)
        if report.interrupted:
            report.saved_before_interrupt = len(_fit_ids(store, names) - before)
    return report


def _run(store: Store, location: str, executor: Executor, todo: list[Job], options: FitOptions,
         select: bool, tolerance: float, refit: bool, report: BatchReport,
         on_done: Callable[[Job, int], None] | None, transfer: str = "load") -> None:
    with executor:
        handles = {}
        for job in todo:
            try:
                handles[_submit(executor, store, location, job, options, transfer)] = job
            except BrdfdbError as exc:  # read here (transfer "send") and unreadable: its failure
                report.failures += [(job.material, str(exc)) for _ in job.models]
        for handle, result, exc in executor.completed(list(handles)):
            job = handles[handle]
            if exc is not None:  # the task failed whole: each of its fits is a failure
                report.failures += [(job.material, _message(exc)) for _ in job.models]
            else:
                problem = _save_guarded(store, job, result, options, select, tolerance, refit, report)
                if problem is not None:
                    report.failures.append((job.material, str(problem)))
            if on_done:
                on_done(job, len(todo))


def _submit(executor: Executor, store: Store, location: str, job: Job, options: FitOptions,
            transfer: str) -> Any:
    if transfer == "load":
        return executor.submit(fit_task, location, job, options)
    m, fitted = store.load_identified(job.material)
    return executor.submit(fit_models, executor.put(m), fitted, job, options)


def _message(exc: BaseException) -> str:
    return str(exc) if isinstance(exc, BrdfdbError) else f"{type(exc).__name__}: {exc}"


def _fit_ids(store: Store, names: list[str]) -> set[int]:
    return {int(f.id) for name in names for f in store.fits(name) if f.id is not None}
