"""Commands that fit models to stored measurements and show the fits: fit, fits."""

from __future__ import annotations

import click
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from brdfdb.cli.common import (
    console,
    existing_store_path,
    json_option,
    print_json,
    print_table,
    safe_text,
    store_option,
    text_callback,
)
from brdfdb.cli.executor_options import dask_maker
from brdfdb.errors import BrdfdbError
from brdfdb.evaluation.metrics import DEFAULT_METRIC, METRICS
from brdfdb.evaluation.select import DEFAULT_TOLERANCE
from brdfdb.fit.fitter import FitOptions
from brdfdb.fit.likelihood import DEFAULT_NOISE, NOISE_MODELS
from brdfdb.jobs.executors import EXECUTORS
from brdfdb.jobs.fit_batch import DEFAULT_MODELS, TRANSFERS, BatchReport, run_batch
from brdfdb.jobs.stores import open_store
from brdfdb.models import resolve_models
from brdfdb.records import FitRecord

METRIC_NAMES = tuple(METRICS)


def register(group: click.Group) -> None:
    for command in (fit_cmd, fits_cmd):
        group.add_command(command)


@click.command("fit")
@click.argument("names", nargs=-1, callback=text_callback("measurement name"))
@click.option("--all", "all_", is_flag=True, help="Fit every measurement in the store.")
@click.option("--models", default=DEFAULT_MODELS,
              help="Comma-separated aliases (lambert, phong, blinn-phong, cook-torrance) or registry keys.")
@click.option("--metric", type=click.Choice(METRIC_NAMES), default=DEFAULT_METRIC,
              help="Error minimised: l2 (Ngan 2005), log (Löw 2012), cbrt (Forés 2012), rel. "
              "All are recorded.")
@click.option("--bands", default=None,
              help="Spectral bands in nm (550, or 450,550,650) or 'all' [default: colour channels]")
@click.option("--optimizer", default=None, help="GLOBAL+LOCAL nlopt stages, e.g. direct+bobyqa, crs2+lbfgs, "
              "mlsl+bobyqa, none+bobyqa [default: direct+bobyqa]")
@click.option("--seed", type=int, default=0, help="Seed of every random choice (fits are deterministic).")
@click.option("--jobs", type=int, default=1, help="Worker processes (--executor dask without --scheduler: "
              "LocalCluster workers, default one per core).")
@click.option("--executor", type=click.Choice(EXECUTORS), default="local", show_default=True,
              help="Where the fits run: local (a process pool) or dask (a dask.distributed cluster).")
@click.option("--scheduler", default=None, metavar="tcp://HOST:8786",
              help="--executor dask: the address of a running Dask scheduler [default: start a LocalCluster]")
@click.option("--transfer", type=click.Choice(["auto", *TRANSFERS]), default="auto", show_default=True,
              help="How a task gets its measurement: load (each worker reads the store) or send (this "
                   "command reads it and sends it to a worker: workers need no access to the store); auto: "
                   "send with --scheduler, else load.")
@click.option("--no-uncertainty", is_flag=True, help="Skip the emcee posterior (faster).")
@click.option("--noise", type=click.Choice(NOISE_MODELS), default=DEFAULT_NOISE, show_default=True,
              help="Noise model of the posterior: additive (equal everywhere), mixed (a^2 + (b f)^2, "
              "grows with the signal; the reported optimum is then weighted by it), auto (mixed where "
              "the data supports it, by BIC; the optimum stays the metric's).")
@click.option("--mcmc-steps", type=click.IntRange(min=50), default=None,
              help="Most steps of the emcee chain per fit [default: 5000].")
@click.option("--mcmc-time", type=click.FloatRange(min=0.5), default=None,
              help="Time limit of the emcee chain per fit, seconds [default: 10].")
@click.option("--refit", is_flag=True,
              help="Fit again where a fit with the same model, metric and bands exists.")
@click.option("--select", "select_", is_flag=True,
              help="Mark the simplest model within --tolerance of the best error (BIC recorded).")
@click.option("--tolerance", type=float, default=DEFAULT_TOLERANCE,
              help="Relative error tolerance of --select.")
@store_option
def fit_cmd(names: tuple[str, ...], all_: bool, models: str, metric: str, bands: str | None,
            optimizer: str | None, seed: int, jobs: int, executor: str, scheduler: str | None,
            transfer: str, no_uncertainty: bool, noise: str,
            mcmc_steps: int | None, mcmc_time: float | None, refit: bool,
            select_: bool, tolerance: float, store_path: str | None) -> None:
    """Fit models to stored measurements and save the fits (resumable; Ctrl-C keeps finished fits)."""
    if all_ and names:
        raise BrdfdbError("give measurement names or --all, not both")
    if not all_ and not names:
        raise BrdfdbError("name the measurements to fit, or pass --all")
    path = existing_store_path(store_path)
    if all_:
        with open_store(path) as store:
            names = tuple(store.names())
        if not names:
            raise BrdfdbError(f"{path}: the store holds no measurements; nothing to fit "
                              "(brdfdb ingest FILES adds them)")
    keys = resolve_models(models)
    options = FitOptions(metric=metric, bands=bands, optimizer=optimizer, seed=seed,
                         uncertainty=not no_uncertainty, noise=noise, max_steps=mcmc_steps,
                         max_time_s=mcmc_time)
    # off when not a terminal: a transient bar still leaves a blank line at the top of a pipe
    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  console=console, transient=True, disable=not console.is_terminal) as progress:
        task = progress.add_task("fitting", total=None)

        def on_done(job, total: int) -> None:
            progress.update(task, total=total, advance=1, description=f"fitted {safe_text(job.material)}")

        report = run_batch(path, list(names), keys, options, jobs=jobs, refit=refit, select=select_,
                           tolerance=tolerance, on_done=on_done,
                           on_plan=lambda total: progress.update(task, total=total),
                           executor=dask_maker(executor, scheduler, jobs),
                           transfer=("send" if scheduler else "load") if transfer == "auto" else transfer)
    _print_report(report)
    if report.interrupted:
        n = report.saved_before_interrupt
        how = " (SIGTERM)" if report.terminated else ""
        click.echo(f"brdfdb: interrupted{how}; {n} fit{'' if n == 1 else 's'} saved by this run. Run the "
                   "same command again to resume: saved fits are skipped, the rest are fitted", err=True)
        raise click.exceptions.Exit(143 if report.terminated else 130)  # 128 + the signal, as shells do
    if report.failures:
        failed = report.failed_materials
        named = ", ".join(failed[:5]) + (f" and {len(failed) - 5} more" if len(failed) > 5 else "")
        raise BrdfdbError(f"{len(report.failures)} fit(s) of {len(failed)} material(s) failed ({named}); "
                          "the reasons are above, the other fits are saved")


def _print_report(report: BatchReport) -> None:
    for material, model in report.skipped:
        console.print(f"{safe_text(material)}: {model} fitted already; skipped (--refit to redo)")
    for material, message in report.failures:
        console.print(f"[red]{safe_text(material)}: failed: {safe_text(message)}[/red]")
    if report.rows:
        print_table(_table(report.rows))
        for line in warning_lines(report.rows):
            console.print(line, highlight=False)
    for material, sel in report.selections.items():
        console.print(f"{safe_text(material)}: selected {sel.chosen}: {safe_text(sel.reason)}")


def _order(r: FitRecord) -> tuple[str, float]:
    return r.material, (float("inf") if r.error is None else r.error)


def _table(rows: list[FitRecord]) -> Table:
    """Error against run time, per material and model."""
    table = Table(title="fits: error under each metric against run time")
    for col in ("material", "model", *METRIC_NAMES, "fit s", "ns/sample", "MCMC s", "warnings"):
        table.add_column(col, justify="left" if col in ("material", "model") else "right")
    previous = None
    for r in sorted(rows, key=_order):
        errs = [_num(r.errors.get(m)) for m in METRIC_NAMES]
        mcmc = f"{r.uncertainty_time_s or 0:.2f}"
        material = "" if r.material == previous else safe_text(r.material)  # once per material
        previous = r.material
        table.add_row(material, r.model, *errs, _fixed(r.wall_time_s, 3), _fixed(r.ns_per_sample, 1), mcmc,
                      str(len(r.warnings)))
    return table


def _fixed(v: float | None, digits: int) -> str:
    return "-" if v is None else f"{v:.{digits}f}"


def warning_lines(rows: list[FitRecord]) -> list[str]:
    """One line per warning of each fit, code first; degenerate ones (the fitted shape is not to be
    trusted) also say what to do."""
    out = []
    for r in sorted(rows, key=_order):
        for w in r.warnings:
            tail = f" — {w.advice}" if w.degenerate and w.advice else ""
            out.append(safe_text(f"{r.material} {r.model}: [{w.code}] {w.text}{tail}"))
    if out:
        out.append("(brdfdb fits NAME lists them again; the report explains each in plain words)")
    return out


def _num(v: float | None) -> str:
    return "-" if v is None else f"{v:.5g}"


@click.command("fits")
@click.argument("name", callback=text_callback("measurement name"))
@json_option
@store_option
def fits_cmd(name: str, as_json: bool, store_path: str | None) -> None:
    """The fits stored for one measurement."""
    with open_store(existing_store_path(store_path), read_only=True) as store:
        records = store.fits(name)
    if as_json:
        print_json([{"id": r.id, **r.to_json()} for r in records])
        return
    if not records:
        console.print(f"{safe_text(name)}: no fits (run brdfdb fit {safe_text(name)})")
        return
    table = Table(title=f"fits of {safe_text(name)}")
    for col in ("fit", "model", "metric", "bands", "error", "params", "fit s", "warnings"):
        table.add_column(col)
    for r in records:
        params = "  ".join(f"{k}={_fmt(v)}" for k, v in r.params.items())
        bands = ",".join(f"{b:g}" for b in r.bands or []) or "colour"
        sel = " (selected)" if r.selected else ""
        table.add_row(str(r.id), r.model + sel, r.metric, bands, _num(r.error), params,
                      f"{r.wall_time_s or 0:.3f}",
                      safe_text("; ".join(f"[{w.code}] {w.text}" for w in r.warnings)))
    print_table(table)


def _fmt(v: float | list | None) -> str:
    """A value, or a per-channel list with a space after each comma (cells wrap between numbers)."""
    if isinstance(v, list):
        return "[" + ", ".join(_num(x) for x in v) + "]"
    return _num(v)
