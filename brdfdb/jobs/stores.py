"""The one function that opens a store: every job (and so every command) goes through it.

A store location is a path to an SQLite file or a ``postgresql://`` URL; the store package's
own opener (:func:`brdfdb.store.open_store`) picks the backend.
"""

from __future__ import annotations

import os
from pathlib import Path

from brdfdb.store import Store, is_empty_database
from brdfdb.store import open_store as open_backend
from brdfdb.store.urls import is_url


def open_store(location: str | Path, *, read_only: bool = False) -> Store:
    """The store at ``location``, read-only (never migrated, never written) or read-write."""
    return open_backend(location if is_url(location) else Path(location), read_only=read_only)


def is_new_store(location: str | Path) -> bool:
    """True where no store exists yet: a file path with no file, or a database with no tables
    (so that a refused first file leaves an empty database as it was, without brdfdb's tables)."""
    if is_url(location):
        return is_empty_database(str(location))
    return not os.path.lexists(location)


def check_new_store(location: str | Path) -> None:
    """Refuse, before any work, a location where no store can be created (a file path)."""
    if not is_url(location):
        Store.check_new_path(Path(location))


def check_readable(location: str | Path) -> None:
    """Open the store read-only and close it: a missing or unusable store is the first error,
    before a command's own argument checks."""
    with open_store(location, read_only=True):
        pass
