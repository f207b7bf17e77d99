"""The store of measurements and fits (DESIGN.md, Store): an SQLite file (the embedded default)
or a PostgreSQL database (``postgresql://USER@HOST/DB``), the same schema and semantics."""

from __future__ import annotations

from pathlib import Path

from brdfdb.store import urls
from brdfdb.store.store import Identity, IngestOutcome, Store


def open_store(location: str | Path, read_only: bool = False) -> Store:
    """The store at ``location``: a ``postgresql://`` URL or an SQLite file's path."""
    if urls.is_url(location):
        from brdfdb.store.postgres import PostgresStore

        return PostgresStore(str(location), read_only=read_only)
    return Store(location, read_only=read_only)


def is_empty_database(url: str) -> bool:
    """Whether the PostgreSQL database at ``url`` has no tables yet (no store made in it)."""
    from brdfdb.store.postgres import is_empty

    return is_empty(url)


__all__ = ["Identity", "IngestOutcome", "Store", "is_empty_database", "open_store"]
