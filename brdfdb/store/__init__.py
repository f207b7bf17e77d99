"""The embedded SQLite store (DESIGN.md, Store)."""

from brdfdb.store.store import Identity, IngestOutcome, Store

__all__ = ["Identity", "IngestOutcome", "Store"]
