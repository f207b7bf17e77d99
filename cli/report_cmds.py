"""The report command: a static HTML site of materials and their fits."""

from __future__ import annotations

from pathlib import Path

import click

from brdfdb.cli.common import console, resolve_store_path, safe_text, store_option, text_callback
from brdfdb.cli.executor_options import dask_maker
from brdfdb.errors import BrdfdbError
from brdfdb.jobs.executors import EXECUTORS
from brdfdb.jobs.interrupts import sigterm_as_interrupt
from brdfdb.jobs.stores import open_store


def _build_with_progress(location: Path, names: list[str], output: Path, jobs: int | None, exports: bool,
                         executor):
    """build_report with materials done / total: a bar on a terminal, one line per page otherwise."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from brdfdb.jobs.report import build_report

    if not console.is_terminal:
        def line(done: int, total: int, name: str) -> None:
            console.print(f"written {done}/{total}: {safe_text(name)}")

        return build_report(location, names, output, jobs=jobs, exports=exports, progress=line,
                            executor=executor)
    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  console=console, transient=True) as bar:
        task = bar.add_task("writing report pages", total=len(names))

        def update(done: int, total: int, name: str) -> None:
            bar.update(task, completed=done, description=f"written: {safe_text(name)}")

        return build_report(location, names, output, jobs=jobs, exports=exports, progress=update,
                            executor=executor)


def register(group: click.Group) -> None:
    group.add_command(report)


@click.command()
@click.argument("names", nargs=-1, callback=text_callback("measurement name"))
@click.option("--all", "all_", is_flag=True, help="Report every measurement in the store.")
@click.option("-o", "--output", "output", type=click.Path(path_type=Path), required=True,
              help="Folder to write the site into (created; report files in it are replaced).")
@click.option("--jobs", type=click.IntRange(min=1), default=None,
              help="Worker processes building pages [default: one per core]")
@click.option("--executor", type=click.Choice(EXECUTORS), default="local", show_default=True,
              help="Where the pages are built: local (a process pool) or dask (a dask.distributed cluster "
                   "whose workers can write into the output folder).")
@click.option("--scheduler", default=None, metavar="tcp://HOST:8786",
              help="--executor dask: the address of a running Dask scheduler [default: start a LocalCluster]")
@click.option("--exports", is_flag=True,
              help="Also write every renderer export of each material and link it (slow: GGX refits).")
@store_option
def report(names: tuple[str, ...], all_: bool, output: Path, jobs: int | None, executor: str,
           scheduler: str | None, exports: bool, store_path: str | None) -> None:
    """Write a static HTML report (index + one page per material) that opens from file://."""
    if all_ == bool(names):
        raise BrdfdbError("give measurement NAMES or --all (not both)")
    make = dask_maker(executor, scheduler, jobs)
    location = resolve_store_path(store_path)
    with open_store(location, read_only=True) as store:
        chosen = store.names() if all_ else list(names)
        for name in chosen:
            store.summary(name)  # an unknown name fails before any file is written
    with sigterm_as_interrupt() as term:
        try:
            result = _build_with_progress(location, chosen, output, jobs, exports, make)
        except KeyboardInterrupt:
            how = " (SIGTERM)" if term else ""
            click.echo(f"brdfdb: interrupted{how}; the pages written so far are kept, the index is not "
                       "updated; run the same command again", err=True)
            raise click.exceptions.Exit(143 if term else 130) from None
    if result.index is None:  # not one page: nothing new is left (an earlier report stays as it was)
        if len(result.failed) == 1:
            name, reason = result.failed[0]
            raise BrdfdbError(f"{name}: no page: {reason}; nothing was written")
        for name, reason in result.failed:
            console.print(f"[red]{safe_text(name)}: no page: {safe_text(reason)}[/red]")
        raise BrdfdbError(f"none of the {len(chosen)} materials has a page (the reasons are above); "
                          "nothing was written")
    console.print(f"wrote {len(result.pages)} material pages; open {safe_text(result.index.resolve())}")
    if len(result.failed) == 1:  # the reason itself is the error line
        name, reason = result.failed[0]
        others = "; the index and the other pages are written" if len(chosen) > 1 else ""
        raise BrdfdbError(f"{name}: no page: {reason}{others}")
    for name, reason in result.failed:
        console.print(f"[red]{safe_text(name)}: no page: {safe_text(reason)}[/red]")
    if result.failed:
        raise BrdfdbError(f"{len(result.failed)} material(s) have no page (the reasons are above); the index "
                          "and the other pages are written")
