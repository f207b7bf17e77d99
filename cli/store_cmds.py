"""Commands on a whole store: store copy (between SQLite files and PostgreSQL databases)."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import click

from brdfdb.cli.common import console, existing_store_path, resolve_store_path, safe_text
from brdfdb.errors import BrdfdbError


def register(group: click.Group) -> None:
    group.add_command(store_group)


@click.group("store")
def store_group() -> None:
    """Whole-store operations."""


@store_group.command("copy")
@click.argument("src")
@click.argument("dst")
@click.option("--overwrite", is_flag=True, help="Replace what DST holds (by default DST must be empty).")
def copy_cmd(src: str, dst: str, overwrite: bool) -> None:
    """Copy the whole store SRC into DST (an SQLite file or postgresql://USER@HOST/DB, either way),
    in one transaction, checked by a checksum of every measurement and fit before it commits."""
    from brdfdb.jobs.stores import open_store
    from brdfdb.store import Store
    from brdfdb.store.copy import copy_store

    source, target = existing_store_path(src), resolve_store_path(dst)
    if _same(source, target):
        raise BrdfdbError(f"{dst}: is the source store itself; name another store to copy into")
    new_file = isinstance(target, Path) and not os.path.lexists(target)
    Store.check_new_path(target)
    try:
        with open_store(source, read_only=True) as s, open_store(target) as d:
            outcome = copy_store(s, d, overwrite=overwrite)
            shown_src, shown_dst = s.path, d.path
    except BaseException:
        if new_file:  # a refused copy leaves no new file behind
            for suffix in ("-wal", "-shm", "-journal", ""):
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(f"{target}{suffix}")
        raise
    console.print(f"copied {outcome.measurements:,} measurements and {outcome.fits:,} fits "
                  f"({outcome.arrays:,} arrays, {outcome.sources:,} source files) from "
                  f"{safe_text(shown_src)} to {safe_text(shown_dst)}; every measurement and fit checked")


def _same(a: Path | str, b: Path | str) -> bool:
    if isinstance(a, str) or isinstance(b, str):
        return a == b
    return b.exists() and os.path.samefile(a, b)
