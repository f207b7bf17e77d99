"""The ingest job: files read into a store, each in its own transaction; batches appended.

Only ``ingest`` creates a store, and only once a file has been read: a first file that is
refused leaves no new store behind (:func:`_discard_new_store`).
"""

from __future__ import annotations

import contextlib
import os
import stat
from collections.abc import Callable, Iterable
from pathlib import Path

from brdfdb.errors import BrdfdbError
from brdfdb.jobs.stores import check_new_store, is_new_store, open_store
from brdfdb.measurement import Measurement
from brdfdb.store import Store
from brdfdb.store.store import AppendOutcome, IngestOutcome
from brdfdb.store.urls import is_url

#: ``read(path) -> Measurement``: a file read (and its names checked) by the caller's rules.
Reader = Callable[[Path], Measurement]


def ingest_files(location: str | Path, files: Iterable[Path], read: Reader, replace: bool = False,
                 on_read: Callable[[Path], None] | None = None,
                 on_stored: Callable[[Path, IngestOutcome, Measurement], None] | None = None) -> None:
    """Read each file and store it (one transaction each); ``on_read(path)`` before each file
    is read, ``on_stored(path, outcome, m)`` after it is stored. An existing store is opened
    (and checked) first; a new one only once a file has been read."""
    new_store = is_new_store(location)
    stored = False
    with contextlib.ExitStack() as stack:
        store: Store | None = None if new_store else stack.enter_context(open_store(location))
        if new_store:
            check_new_store(location)
        try:
            for path in files:
                if on_read:
                    on_read(path)
                m = read(path)
                if store is None:  # opened (created) only once a file has been read
                    store = stack.enter_context(open_store(location))
                outcome = store.ingest(m, replace=replace)
                stored = True
                if on_stored:
                    on_stored(path, outcome, m)
        except BaseException:
            if new_store and not stored and not is_url(location):  # a database: never opened
                stack.close()
                _discard_new_store(Path(location))
            raise


def _discard_new_store(path: Path) -> None:
    """Remove a store this ingest created and left empty (a refused first file): a refused ingest
    leaves no new file behind. Only a regular file that is an empty store is removed."""
    with contextlib.suppress(OSError, BrdfdbError):
        if not stat.S_ISREG(os.lstat(path).st_mode):
            return
        with open_store(path, read_only=True) as store:
            if store.names():
                return
        for suffix in ("-wal", "-shm", "-journal", ""):
            with contextlib.suppress(FileNotFoundError):
                os.unlink(f"{path}{suffix}")


def append_files(location: str | Path, files: Iterable[Path], into: str, max_samples: int,
                 on_appended: Callable[[Path, AppendOutcome], None] | None = None) -> None:
    """Each file (a filled plan, goniometer CSV) a batch appended to ``into``, in its own
    transaction, with its provenance (the file's comments)."""
    from brdfdb.io.isotropy import decide
    from brdfdb.plan.plan_csv import provenance, read_batch

    with open_store(location) as store:
        for path in files:
            batch = read_batch(path, store.load(into), max_samples=max_samples)
            out = store.append_samples(into, batch, {"comments": provenance(batch),
                                                     "format": batch.source.format}, isotropy=decide)
            if on_appended:
                on_appended(path, out)
