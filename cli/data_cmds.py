"""Commands on the store's measurements: ingest, ls, show, rm, convert, check-store."""

from __future__ import annotations

from pathlib import Path

import click
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from brdfdb import io as bio
from brdfdb.cli.common import (
    console,
    existing_store_path,
    json_option,
    print_json,
    print_table,
    printable,
    resolve_store_path,
    safe_text,
    store_option,
    text_callback,
)
from brdfdb.convert import TARGETS as CONVERT_TARGETS
from brdfdb.errors import BrdfdbError
from brdfdb.grids import GRIDS
from brdfdb.io.limits import BYTES_PER_SAMPLE, DEFAULT_MAX_SAMPLES, VALUES_PER_SAMPLE
from brdfdb.jobs.ingest import append_files, ingest_files
from brdfdb.jobs.stores import open_store
from brdfdb.records import CatalogueEntry
from brdfdb.sanitize import shorten

#: Longest piece of file-given text (a name, a channel list) in an ingest status line.
STATUS_PIECE = 200


def register(group: click.Group) -> None:
    for command in (ingest, ls, show, rm, convert, check_store):
        group.add_command(command)


@click.command()
@click.argument("files", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--name", callback=text_callback("--name"),
              help="Name in the store (one file only) [default: the file name's stem]")
@click.option("--format", "fmt", type=click.Choice(["auto", *bio.FORMATS]), default="auto",
              help="File format; auto detects from the content, then the extension.")
@click.option("--grid", type=click.Choice(GRIDS), default=None,
              help="Sampling of formats evaluated at ingest (RGL .bsdf): the file's incidence angles "
                   "times a dense outgoing grid, or the MERL half/difference grid [default: native]")
@click.option("--replace", is_flag=True, help="Overwrite a measurement of the same name.")
@click.option("--into", default=None, metavar="NAME",
              help="Append the files' samples to stored measurement NAME (goniometer CSV, e.g. a filled "
              "`brdfdb plan` file; each file one batch, its provenance kept; NAME's fits are deleted).")
@click.option("--max-samples", type=click.IntRange(min=1), default=DEFAULT_MAX_SAMPLES,
              help="Refuse a file that would give more samples (direction pairs) than this, before "
                   f"reading it whole; also allows {VALUES_PER_SAMPLE} values (samples x channels) "
                   f"and {BYTES_PER_SAMPLE} file bytes per sample.")
@store_option
def ingest(files: tuple[Path, ...], name: str | None, fmt: str, grid: str | None, replace: bool,
           into: str | None, max_samples: int, store_path: str | None) -> None:
    """Read measurement files into the store (each file is one transaction)."""
    if name is not None and not name.strip():
        raise BrdfdbError(f"--name {name!r}: a name needs a character other than spaces")
    if into is not None:
        if name or replace or grid or fmt not in ("auto", "csv"):
            raise BrdfdbError("--into appends goniometer CSV samples; it takes no --name, --replace, --grid "
                              "or other --format")
        _append(files, into, max_samples, store_path)
        return
    if name and len(files) > 1:
        raise BrdfdbError("--name needs exactly one file")
    options: dict[str, object] = {"max_samples": max_samples}
    if grid is not None:
        options["grid"] = grid
    with _progress() as progress:
        task = progress.add_task("ingest", total=len(files))

        def read(path: Path):
            return _utf8_names(bio.read_measurement(path, fmt, name, **options), path)

        def reading(path: Path) -> None:
            progress.update(task, description=f"reading {safe_text(path.name)}")

        def stored(path: Path, outcome, m) -> None:
            progress.advance(task)
            _report_ingest(progress, path, outcome, m)

        ingest_files(resolve_store_path(store_path), files, read, replace, on_read=reading, on_stored=stored)


def _utf8_names(m, path: Path):
    """The measurement with text a store can hold: a file name in bytes that are not UTF-8 is
    kept as it is shown (``b\\xff.astm``); a name taken from such a file name is refused."""
    try:
        m.source.file_name.encode("utf-8")
    except UnicodeEncodeError:
        m.source.file_name = printable(m.source.file_name)
    try:
        m.name.encode("utf-8")
    except UnicodeEncodeError:
        raise BrdfdbError(f"{printable(path)}: the file name is not UTF-8 text, so it cannot be the "
                          "measurement's name; give one with --name") from None
    return m


def _append(files: tuple[Path, ...], into: str, max_samples: int, store_path: str | None) -> None:
    """Each file a batch appended to ``into``, in its own transaction."""
    def appended(path: Path, out) -> None:
        name = safe_text(shorten(into, STATUS_PIECE))
        fits = (f"; {_fits(out.fits_deleted)} of the earlier data deleted (brdfdb fit {name} fits it "
                "again)") if out.fits_deleted else ""
        console.print(f"'{name}': {out.added:,} samples appended from "
                      f"{safe_text(shorten(str(path), STATUS_PIECE))} (batch {out.batch}; "
                      f"{out.n_samples:,} samples now){fits}")
        if out.isotropy_now is not None:
            console.print(f"'{name}': now {_isotropy_words(out.isotropy_now)}")

    append_files(existing_store_path(store_path), files, into, max_samples, appended)


def _isotropy_words(isotropy: tuple[bool, str]) -> str:
    """What the appended samples showed about the material's isotropy, in a line."""
    isotropic, basis = isotropy
    if isotropic:
        return ("isotropic: values at the same angles from several incidence azimuths agree "
                "(anisotropic models are no longer needed for it)")
    why = ("values at the same angles from several incidence azimuths differ" if basis == "values"
           else "several incidence azimuths, none comparable, so it is kept 4D")
    return f"anisotropic: {why} (fit an anisotropic model, e.g. heitz2014:ggx_schlick)"


def _report_ingest(progress: Progress, path: Path, outcome, m) -> None:
    # each piece from the file shortened before escaping, so that the line stays short and whole
    name = safe_text(shorten(outcome.name, STATUS_PIECE))
    if outcome.status == "duplicate":
        existing = safe_text(shorten(outcome.existing_name, STATUS_PIECE))
        progress.console.print(f"{safe_text(shorten(str(path), STATUS_PIECE))}: same bytes already "
                               f"stored as '{existing}'; skipped")
        return
    if outcome.status == "unchanged":
        kept = f", {_fits(outcome.fits)} kept" if outcome.fits else ""
        progress.console.print(f"'{name}': {safe_text(shorten(str(path), STATUS_PIECE))} has the bytes "
                               f"stored already and reads the same; nothing replaced{kept}")
        return
    channels = safe_text(shorten(m.channels.describe(), STATUS_PIECE))
    progress.console.print(f"{outcome.status} '{name}': {m.n_samples:,} samples, {channels}"
                           f"{_masked_note(m.n_masked_samples, m.n_partly_masked)}")
    if outcome.status == "replaced" and outcome.fits:
        progress.console.print(f"'{name}': {_fits(outcome.fits)} of the replaced data deleted "
                               f"(brdfdb fit {name} fits it again)")


def _fits(n: int) -> str:
    return f"its {n} fit{'' if n == 1 else 's'}"


def _masked_note(masked: int, partly: int) -> str:
    """Masked samples (no valid channel: below the horizon, no data) and partly masked ones."""
    note = f", {masked:,} masked (no valid channel)" if masked else ""
    return note + (f", {partly:,} partly masked (some channels invalid)" if partly else "")


def _progress() -> Progress:
    return Progress(TextColumn("{task.description}"), BarColumn(),
                    TextColumn("{task.completed}/{task.total}"), TimeElapsedColumn(),
                    console=console, transient=True, disable=not console.is_terminal)


def _coverage(s: CatalogueEntry) -> str:
    return (f"θi {s.theta_i_min_deg:.0f}–{s.theta_i_max_deg:.0f}° "
            f"θo {s.theta_o_min_deg:.0f}–{s.theta_o_max_deg:.0f}°")


@click.command()
@json_option
@store_option
def ls(as_json: bool, store_path: str | None) -> None:
    """List the stored measurements."""
    with open_store(existing_store_path(store_path), read_only=True) as store:
        rows = store.summaries()
    if as_json:
        print_json([r.to_json() for r in rows])
        return
    table = Table(title=f"{len(rows)} measurements", caption="masked: samples with no valid channel "
                  "(below the horizon or no data); +N partly: samples with some channels invalid")
    for col in ("name", "format", "channels", "samples", "masked", "grid", "coverage", "fits"):
        table.add_column(col, justify="right" if col in ("samples", "masked", "fits") else "left")
    for r in rows:
        partly = f" +{r.n_partly_masked:,} partly" if r.n_partly_masked else ""
        masked = f"{r.n_masked_samples:,}{partly}"
        table.add_row(safe_text(r.name), r.format, safe_text(r.describe_channels()), f"{r.n_samples:,}",
                      masked, r.grid, _coverage(r), str(r.n_fits))
    print_table(table)


@click.command()
@click.argument("name", callback=text_callback("measurement name"))
@json_option
@store_option
def show(name: str, as_json: bool, store_path: str | None) -> None:
    """Show one measurement: catalogue entry, source metadata and fits."""
    with open_store(existing_store_path(store_path), read_only=True) as store:
        summary = store.summary(name).to_json()
        metadata = store.metadata(name)
        fits = store.fits(name)
        batches = store.batches(name)
    if as_json:
        print_json({"measurement": summary, "metadata": metadata,
                    "fits": [{"id": f.id, **f.to_json()} for f in fits], "batches": batches})
        return
    table = Table(show_header=False, title=safe_text(name))
    table.add_column("field", style="bold")
    table.add_column("value")
    for key, value in _show_order(summary):
        shown = ", ".join(map(_short, value)) if isinstance(value, list) else value
        table.add_row(key, safe_text(shown))
    print_table(table)
    meta = Table(title="source metadata")
    meta.add_column("key")
    meta.add_column("value")
    for key, value in metadata.items():
        meta.add_row(safe_text(key), safe_text(value))
    print_table(meta)
    for b in batches:
        console.print(f"batch {b['batch']}: {b['n_samples']:,} samples appended from "
                      f"{safe_text(b['source_file'])} at {b['appended_at']} (rows from "
                      f"{b['first_sample']:,})")
    for fit in fits:
        console.print(f"fit {fit.id}: {fit.model} {fit.metric} error {fit.error}")


def _show_order(summary: dict) -> list[tuple[str, object]]:
    """The catalogue fields, the masked counts together and each saying what it counts."""
    masked = {"n_masked_samples": "n_masked_samples", "n_partly_masked": "n_partly_masked",
              "n_masked": "n_masked_values"}
    out = []
    for key, value in summary.items():
        if key == "n_masked":
            out += [(label, summary[k]) for k, label in masked.items()]
        elif key not in masked:
            out.append((key, value))
    return out


def _short(v: object) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


@click.command()
@click.argument("names", nargs=-1, required=True, callback=text_callback("measurement name"))
@store_option
def rm(names: tuple[str, ...], store_path: str | None) -> None:
    """Remove measurements (and their fits) from the store."""
    with open_store(existing_store_path(store_path)) as store:
        for name in names:
            store.remove(name)
            console.print(f"removed '{safe_text(name)}'")


@click.command()
@click.argument("name", callback=text_callback("measurement name"))
@click.option("--to", "target", type=click.Choice(CONVERT_TARGETS), required=True, help="Output format.")
@click.option("-o", "--output", type=click.Path(path_type=Path), required=True,
              help="Output file.")
@click.option("--illuminant", default="D65", help="Illuminant for spectral data written as RGB (MERL).")
@click.option("--space", default="sRGB", help="Linear RGB working space for spectral data written as RGB.")
@store_option
def convert(name: str, target: str, output: Path, illuminant: str, space: str,
            store_path: str | None) -> None:
    """Write a stored measurement as a MERL .binary (resampled to its grid) or a goniometer CSV."""
    from brdfdb.convert import convert_measurement

    with open_store(existing_store_path(store_path), read_only=True) as store:
        m = store.load(name)
        # with batches appended, the source file holds only the first of them
        original = None if store.batches(name) else store.source_bytes(name)
    result = convert_measurement(m, target, illuminant=illuminant, space=space, original=original)
    from brdfdb.safeio import write_file

    write_file(output, result.data)  # fresh file renamed into place, never through a link
    console.print(f"wrote {safe_text(output)} ({'; '.join([target, *result.notes])})")
    for warning in result.warnings:
        click.echo(f"brdfdb: warning: {printable(warning)}", err=True)


@click.command("check-store")
@store_option
def check_store(store_path: str | None) -> None:
    """Read the whole store and name every damaged part: SQLite's own checks, every array against
    its checksum, every source file against its sha256, every fit record (nothing is written)."""
    path = existing_store_path(store_path)
    with open_store(path, read_only=True) as store:
        check = store.verify()
    for problem in check.problems:
        console.print(f"damaged: {safe_text(problem)}")
    read = (f"{check.measurements:,} measurements, {check.fits:,} fits, {check.arrays:,} arrays, "
            f"{check.sources:,} source files")
    if check.problems:
        n = len(check.problems)
        raise BrdfdbError(f"{path}: {n:,} damaged part{'s' * (n != 1)} (listed above) among {read}; "
                          "ingest damaged measurements again with --replace, refit damaged fits with "
                          "--refit, or restore the store from a backup")
    unchecked = (f"; {check.unchecked_arrays:,} arrays were stored before checksums (the next command "
                 "that writes to the store, such as ingest, fit or rm, adds them)"
                 if check.unchecked_arrays else "")
    console.print(f"{safe_text(store.path)}: ok: {read} read and checked{unchecked}")  # no password
