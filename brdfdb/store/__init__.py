"""The embedded SQLite store (DESIGN.md, Store)."""

from brdfdb.store.store import IngestOutcome, Store

__all__ = ["IngestOutcome", "Store"]
