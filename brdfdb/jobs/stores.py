"""The one function that opens a store: every job (and so every command) goes through it.

A store location is a path to an SQLite file today; a database URL plugs in here, through the
store package's own opener, without any caller changing.
"""

from __future__ import annotations

from pathlib import Path

from brdfdb.store import Store


def open_store(location: str | Path, *, read_only: bool = False) -> Store:
    """The store at ``location``, read-only (never migrated, never written) or read-write."""
    return Store(Path(location), read_only=read_only)


def check_new_store(location: str | Path) -> None:
    """Refuse, before any work, a location where no store can be created."""
    Store.check_new_path(Path(location))


def check_readable(location: str | Path) -> None:
    """Open the store read-only and close it: a missing or unusable store is the first error,
    before a command's own argument checks."""
    with open_store(location, read_only=True):
        pass
