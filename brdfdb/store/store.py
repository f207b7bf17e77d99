"""The embedded SQLite store of measurements and fits (DESIGN.md, Store).

Every write is one transaction (``BEGIN IMMEDIATE`` ... ``COMMIT``), so a failed ingest or fit
leaves the store exactly as it was. The journal is WAL, so readers (``brdfdb report``) never
block a writer; a writer waits for another writer with SQLite's busy timeout, and an operation
that still finds the store locked is retried with backoff (:func:`_retry_locked`), so that
"database is locked" never reaches the user while other brdfdb processes make progress.

Opening never changes a file that is not a brdfdb store (:func:`brdfdb.store.schema.recognise`),
and a read-only store never writes: it is opened ``mode=ro``, and ``immutable`` where SQLite
cannot open a WAL file read-only (a read-only medium). Every array is checked against its
checksum and every source file against its sha256 as it is read; :meth:`Store.verify` checks
them all.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import random
import shutil
import sqlite3
import stat
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from brdfdb.errors import BrdfdbError, NotFoundError, StoreError
from brdfdb.measurement import Channels, Measurement, SourceInfo, masked_sample_counts
from brdfdb.records import CatalogueEntry, FitRecord
from brdfdb.records.fit import options_hash
from brdfdb.store import arrays, schema, urls
from brdfdb.store.digest import identified

#: How long one attempt waits for another writer inside SQLite (ms).
BUSY_TIMEOUT_MS = 60_000

#: Total time an operation keeps retrying on "database is locked" / busy (s), and the backoff
#: between attempts (doubling, with jitter so that two waiting processes do not retry in step).
LOCK_WAIT_S = 600.0
BACKOFF_FIRST_S = 0.01
BACKOFF_MAX_S = 2.0

#: A committed change must leave this much room on the disk beyond what merging the
#: write-ahead log into the store takes, so that the next small write (``rm``) still fits.
ROOM_MARGIN_BYTES = 256 * 1024

#: The write-ahead log is cut back to this size whenever it restarts (a big ingest would
#: otherwise keep its full size on the disk for as long as any connection is open).
WAL_SIZE_LIMIT_BYTES = 4 * 1024 * 1024
#: Threads that decode a measurement's or fit's arrays at once (one per array at most matters).
DECODE_THREADS = min(4, os.cpu_count() or 1)
#: Isotropy bases decided from the samples (decided again as samples are appended).
SAMPLE_BASES = ("sampling", "values", "unrecorded")
#: ``rule(angles, values, valid) -> (isotropic, basis)``: e.g. :func:`brdfdb.io.isotropy.decide`.
IsotropyRule = Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[bool, str]]

#: Lines of SQLite's own integrity check that check-store shows (the first say where).
SQLITE_PROBLEMS_SHOWN = 10

_T = TypeVar("_T")

#: Arrays of a measurement kept as BLOBs; weights are optional.
_SAMPLE_ARRAYS = ("angles", "values", "valid", "weights")


@dataclass(frozen=True)
class IngestOutcome:
    """What an ingest did: ``added``, ``replaced``, ``unchanged`` (``--replace`` with the bytes
    stored already, read the same: nothing changed, its fits kept) or ``duplicate`` (same bytes
    stored under another name). ``fits`` counts the fits kept (unchanged) or deleted (replaced)."""

    status: str
    name: str
    existing_name: str | None = None
    fits: int = 0


@dataclass(frozen=True)
class AppendOutcome:
    """What appending a batch did: its number (1 for the first batch appended), the samples it
    added and the measurement now holds, and the fits of the earlier data that were deleted."""

    name: str
    batch: int
    added: int
    n_samples: int
    fits_deleted: int
    #: (isotropic, basis) decided again from all the samples, where that changed the flag.
    isotropy_now: tuple[bool, str] | None = None


@dataclass(frozen=True)
class Identity:
    """Which stored measurement a name meant when it was loaded.

    A replaced measurement gets a new id (:meth:`Store.ingest` inserts the new row before it
    deletes the old one, so SQLite cannot hand the old id out again). One removed and ingested
    again may get the old id back: its source's sha256, grid, sample count and ingest time tell
    it apart, and a digest of its stored sample arrays catches the same bytes read into other
    values within the same second (found by the property test in test_fit_identity.py).
    """

    id: int
    sha256: str
    grid: str
    n_samples: int
    ingested_at: str
    arrays: str  # sha256 over the stored sample-array rows

    @classmethod
    def of(cls, row: sqlite3.Row, array_rows: list[sqlite3.Row]) -> Identity:
        return cls(int(row["id"]), str(row["sha256"]), str(row["grid"]), int(row["n_samples"]),
                   str(row["ingested_at"]), _digest(array_rows))


class DamagedStoreError(StoreError):
    """A part of the store (``what``: a measurement's array, a fit, a source file) is damaged."""

    def __init__(self, message: str, what: str, detail: str) -> None:
        super().__init__(message)
        self.what, self.detail = what, detail


@dataclass
class StoreCheck:
    """What :meth:`Store.verify` read, and each damaged part it found (one line each)."""

    measurements: int = 0
    fits: int = 0
    arrays: int = 0
    sources: int = 0
    unchecked_arrays: int = 0  # written before checksums (schema < 4): decoded, not checksummed
    problems: list[str] = field(default_factory=list)


class Store:
    """A brdfdb store in one SQLite file (created on first use).

    ``Store(URL)`` with a ``postgresql://`` URL is a :class:`brdfdb.store.postgres.PostgresStore`
    (the same queries on a server; :func:`brdfdb.store.open_store` is the named way to ask).
    """

    #: The prefix of the name a replaced measurement holds inside its ingest transaction (a
    #: name no user can give; PostgreSQL text cannot hold NUL, so its backend has another).
    _TEMP_NAME_PREFIX = "\x00"

    def __new__(cls, path: str | Path, *, read_only: bool = False) -> Store:
        if cls is Store and urls.is_url(path):
            from brdfdb.store.postgres import PostgresStore

            return super().__new__(PostgresStore)
        return super().__new__(cls)

    def __init__(self, path: str | Path, *, read_only: bool = False) -> None:
        self.path = Path(path)
        self.read_only = read_only
        try:
            self._conn, self.version = (_open_read_only if read_only else _open_read_write)(self.path)
        except schema.NotAStoreError as exc:
            raise StoreError(f"{self.path}: not a brdfdb store: {exc}; nothing was changed") from None
        except schema.NewerStoreError as exc:
            raise StoreError(f"{self.path}: {exc}") from None
        except sqlite3.OperationalError as exc:
            if _is_locked(exc) or "readonly" in str(exc) or "full" in str(exc):
                raise _store_error(self.path, exc) from None
            if "unable to open" in str(exc) and not _writable(self.path):
                raise StoreError(f"{self.path}: the store is read-only (its file or folder cannot be "
                                 "written); nothing was changed") from None
            raise StoreError(f"{self.path}: not a usable brdfdb store ({exc})") from None
        except sqlite3.DatabaseError as exc:
            raise StoreError(f"{self.path}: not a usable brdfdb store ({exc})") from None
        self._conn.store_path = self.path  # from now on a damaged file is reported as such

    @staticmethod
    def check_new_path(path: str | Path) -> None:
        """Raise the error opening a store at ``path`` would raise for its place (a folder, a
        missing folder), without creating anything: a command can read its input first and
        create the store only when it has something to put in it."""
        if urls.is_url(path):
            from brdfdb.store.postgres import check_reachable

            check_reachable(str(path))
            return
        _check_path(Path(path), read_only=False)

    # -- lifetime -----------------------------------------------------------------------------
    def close(self) -> None:
        self._conn.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @contextmanager
    def transaction(self) -> Iterator[sqlite3.Connection]:
        """One write transaction; rolled back on any exception (KeyboardInterrupt included)."""
        try:
            _retry_locked(lambda: self._conn.execute("BEGIN IMMEDIATE"))
        except sqlite3.Error as exc:
            raise _store_error(self.path, exc) from None
        try:
            yield self._conn
            self._check_room()
            _retry_locked(lambda: self._conn.execute("COMMIT"))
        except BaseException as exc:
            _rollback(self._conn)
            if isinstance(exc, sqlite3.Error) or (isinstance(exc, StoreError) and "disk" in str(exc)):
                _release_wal(self._conn)
            if isinstance(exc, sqlite3.Error):
                raise _store_error(self.path, exc) from None
            raise

    def _check_room(self) -> None:
        """Refuse a change the disk could take into the log but not into the store file.

        A committed transaction waits in the write-ahead log until a checkpoint copies it into
        the store file; on a nearly full disk that copy fails, the log stays, and from then on
        no write fits (not even ``rm``). So the store must be able to grow to its new size.
        """
        page_size = self._conn.execute("PRAGMA page_size").fetchone()[0]
        pages = self._conn.execute("PRAGMA page_count").fetchone()[0]
        growth = pages * page_size - self.path.stat().st_size
        if growth <= 0:
            return
        # Pages still in SQLite's cache reach the log only at COMMIT; every new page passes
        # through the log, so the log must reach at least ``growth`` bytes.
        wal = self.path.with_name(self.path.name + "-wal")
        log_to_come = max(0, growth - (wal.stat().st_size if wal.exists() else 0))
        need = growth + log_to_come + ROOM_MARGIN_BYTES
        free = shutil.disk_usage(self.path.parent).free
        if free < need:
            raise StoreError(f"{self.path}: the disk is nearly full: {_mb(free)} free, and the store needs "
                             f"{_mb(need)} to take this change; nothing was changed (free space on that "
                             "disk, or move the store to a larger one)")

    # -- measurements ---------------------------------------------------------------------------
    def ingest(self, m: Measurement, *, replace: bool = False) -> IngestOutcome:
        """Add a measurement in one transaction; same bytes (and grid) already stored: duplicate.

        ``replace`` with the same bytes, read the same, changes nothing and keeps the fits
        (``unchanged``); otherwise the old measurement goes with its fits, and the outcome
        counts them. The sha256 is the store's own (:func:`brdfdb.store.digest.identified`).
        """
        m = identified(m)
        with self.transaction() as conn:
            dup = conn.execute("SELECT name FROM measurements WHERE sha256 = ? AND grid = ?",
                               (m.source.sha256, m.grid)).fetchone()
            if dup is not None and not (replace and dup[0] == m.name):
                return IngestOutcome("duplicate", m.name, dup[0])
            clash = conn.execute("SELECT * FROM measurements WHERE name = ?", (m.name,)).fetchone()
            if clash is not None and not replace:
                raise StoreError(f"{self.path}: a measurement named {m.name!r} exists already "
                                 "(use --replace to overwrite it, or --name to choose another)")
            if clash is None:
                self._insert_measurement(conn, m)
                return IngestOutcome("added", m.name)
            n_fits = int(conn.execute("SELECT COUNT(*) FROM fits WHERE measurement_id = ?",
                                      (clash["id"],)).fetchone()[0])
            if self._same_as_stored(conn, clash, m):
                return IngestOutcome("unchanged", m.name, fits=n_fits)
            # The new row first, under a free name, so that its id is not the old one's (SQLite
            # reuses the largest id once it is deleted): a fit of the old data is refused.
            tag = f"{self._TEMP_NAME_PREFIX}replaced {clash['id']}"
            conn.execute("UPDATE measurements SET name = ?, grid = ? WHERE id = ?", (tag, tag, clash["id"]))
            self._insert_measurement(conn, m)
            conn.execute("DELETE FROM measurements WHERE id = ?", (clash["id"],))
            _drop_orphan_sources(conn)
        return IngestOutcome("replaced", m.name, fits=n_fits)

    def _same_as_stored(self, conn: sqlite3.Connection, row: sqlite3.Row, m: Measurement) -> bool:
        """Whether ``m`` is what ``row`` holds: catalogue, metadata and every sample array (the
        same bytes read by another brdfdb version may give other values)."""
        if any(row[k] != v for k, v in _catalogue(m).items()):
            return False
        meta = [(r["key"], r["value"]) for r in conn.execute(
            "SELECT key, value FROM metadata WHERE measurement_id = ? ORDER BY ord", (row["id"],))]
        if meta != [(k, str(v)) for k, v in m.metadata.items()]:
            return False
        stored = {r["name"]: self._decode(r, f"measurement {m.name!r}: array {r['name']!r}") for r in
                  conn.execute("SELECT * FROM sample_arrays WHERE measurement_id = ?", (row["id"],))}
        new = {k: np.asarray(getattr(m, k)) for k in _SAMPLE_ARRAYS if getattr(m, k) is not None}
        return stored.keys() == new.keys() and all(
            stored[k].dtype == new[k].dtype and stored[k].shape == new[k].shape
            and stored[k].tobytes() == np.ascontiguousarray(new[k]).tobytes() for k in new)

    def _insert_measurement(self, conn: sqlite3.Connection, m: Measurement) -> None:
        row = {**_catalogue(m), "ingested_at": _now()}
        cols, marks = ", ".join(row), ",".join("?" * len(row))
        mid = int(conn.execute(f"INSERT INTO measurements ({cols}) VALUES ({marks}) RETURNING id",
                               tuple(row.values())).fetchone()[0])
        conn.executemany("INSERT INTO metadata (measurement_id, ord, key, value) VALUES (?,?,?,?)",
                         [(mid, i, k, str(v)) for i, (k, v) in enumerate(m.metadata.items())])
        schema.stamp_row(conn, mid)
        if m.source.data is not None:
            codec, blob = arrays.pack(m.source.data)
            conn.execute("INSERT OR IGNORE INTO sources (sha256, size, codec, data) VALUES (?,?,?,?)",
                         (m.source.sha256, len(m.source.data), codec, blob))
        for name in _SAMPLE_ARRAYS:
            value = getattr(m, name)
            if value is not None:
                _insert_array(conn, "sample_arrays", mid, name, value)

    def append_samples(self, name: str, batch: Measurement, record: dict[str, Any],
                       isotropy: IsotropyRule | None = None) -> AppendOutcome:
        """Append ``batch``'s samples to measurement ``name`` in one transaction, with the batch's
        provenance (``record``: JSON-ready, e.g. the plan it came from) in the ``batches`` table.

        ``isotropy(angles, values, valid) -> (isotropic, basis)`` decides the isotropy flag again
        from all the samples, where it was decided from the samples before (new azimuths may
        show an anisotropy, or give the comparisons that show there is none).

        The fits of the earlier data are deleted with it (a fit is of the data it was made from,
        as after ``ingest --replace``). Refused: a name not stored, a measurement on a regular
        grid (solid-angle weights), other channels, and bytes appended (or ingested) already.
        """
        if self.version < schema.BATCHES_VERSION:
            raise StoreError(f"{self.path}: the store was opened read-only at schema {self.version}; "
                             "appending needs a writable store")
        batch = identified(batch)
        with self.transaction() as conn:
            row = self._measurement_row(name)
            mid = int(row["id"])
            self._refuse_repeated_batch(conn, row, batch)
            m = self.load(name)
            if m.grid != "scattered" or m.weights is not None:
                raise StoreError(f"{name}: is on the {m.grid} grid; samples can be appended only to a "
                                 "measurement of scattered direction pairs")
            if batch.channels != m.channels:
                raise StoreError(f"{batch.source.file_name}: channels {batch.channels.describe()} are not "
                                 f"those of {name} ({m.channels.describe()})")
            first = m.n_samples
            m.angles = np.concatenate([m.angles, batch.angles])
            m.values = np.concatenate([m.values, batch.values])
            m.valid = np.concatenate([m.valid, batch.valid])
            conn.execute("DELETE FROM sample_arrays WHERE measurement_id = ?", (mid,))
            for aname in ("angles", "values", "valid"):
                _insert_array(conn, "sample_arrays", mid, aname, getattr(m, aname))
            cat = _catalogue(m)
            conn.execute("UPDATE measurements SET n_samples = ?, n_masked = ?, theta_i_min_deg = ?, "
                         "theta_i_max_deg = ?, theta_o_min_deg = ?, theta_o_max_deg = ?, "
                         "n_masked_samples = ?, n_partly_masked = ? WHERE id = ?",
                         (*(cat[c] for c in _APPENDED_COLUMNS), mid))
            isotropy_now = self._decide_isotropy_again(conn, mid, m, isotropy)
            schema.stamp_row(conn, mid)  # the catalogue entry changed: its checksum follows
            n_fits = conn.execute("DELETE FROM fits WHERE measurement_id = ?", (mid,)).rowcount
            ord_ = int(conn.execute("SELECT COALESCE(MAX(ord), 0) + 1 FROM batches WHERE measurement_id = ?",
                                    (mid,)).fetchone()[0])
            conn.execute("INSERT INTO batches (measurement_id, ord, first_sample, n_samples, source_file,"
                         " sha256, appended_at, record) VALUES (?,?,?,?,?,?,?,?)",
                         (mid, ord_, first, batch.n_samples, batch.source.file_name, batch.source.sha256,
                          _now(), json.dumps(record, allow_nan=False)))
        return AppendOutcome(name, ord_, batch.n_samples, m.n_samples, int(n_fits), isotropy_now)

    def _decide_isotropy_again(self, conn: sqlite3.Connection, mid: int, m: Measurement,
                               isotropy: IsotropyRule | None) -> tuple[bool, str] | None:
        """The flag decided again from ``m``'s samples (all of them, appended ones included), where
        it came from samples before; written, and returned, if it changed."""
        if isotropy is None or self.version < schema.SURFACE_FRAME_VERSION:
            return None
        if m.isotropy_basis not in SAMPLE_BASES:  # the format or the maker said so: it stays
            return None
        now = isotropy(m.angles, m.values, m.valid)
        if now == (m.isotropic, m.isotropy_basis):
            return None
        conn.execute("UPDATE measurements SET isotropic = ?, isotropy_basis = ? WHERE id = ?",
                     (int(now[0]), now[1], mid))
        return now if now[0] != m.isotropic else None

    def _refuse_repeated_batch(self, conn: sqlite3.Connection, row: sqlite3.Row, batch: Measurement) -> None:
        sha = batch.source.sha256
        if sha and sha == row["sha256"]:
            raise StoreError(f"{batch.source.file_name}: these bytes are the file {row['name']!r} was "
                             "ingested from; nothing appended")
        dup = conn.execute("SELECT ord, appended_at FROM batches WHERE measurement_id = ? AND sha256 = ?",
                           (row["id"], sha)).fetchone()
        if dup is not None:
            raise StoreError(f"{batch.source.file_name}: these bytes were appended to {row['name']!r} "
                             f"already (batch {dup['ord']}, {dup['appended_at']}); nothing appended")

    def batches(self, name: str) -> list[dict[str, Any]]:
        """The batches appended to a measurement, in order (none before schema v5)."""
        row = self._measurement_row(name)
        if self.version < schema.BATCHES_VERSION:
            return []
        out = []
        rows = self._conn.execute("SELECT * FROM batches WHERE measurement_id = ? ORDER BY ord", (row["id"],))
        for r in rows.fetchall():
            try:
                record = json.loads(r["record"])
            except (TypeError, ValueError):
                what = f"measurement {name!r}: batch {r['ord']}"
                raise self._damaged(what, "its record is not JSON") from None
            out.append({"batch": r["ord"], "first_sample": r["first_sample"], "n_samples": r["n_samples"],
                        "source_file": r["source_file"], "sha256": r["sha256"],
                        "appended_at": r["appended_at"], "record": record})
        return out

    def _measurement_row(self, name: str) -> sqlite3.Row:
        row = self._conn.execute("SELECT * FROM measurements WHERE name = ?", (name,)).fetchone()
        if row is None:
            raise self._not_found(name)
        return row

    def _checked_row(self, name: str) -> sqlite3.Row:
        """The measurement's row, its catalogue entry (row and metadata) checked against its
        checksum (stores of schema v5 on)."""
        row = self._measurement_row(name)
        if self.version < schema.ROW_CHECKSUM_VERSION:
            return row
        stored = row["row_sha256"]
        if stored is None:
            raise self._damaged(f"measurement {name!r}", "its catalogue entry has no checksum")
        if stored != schema.row_checksum(row, schema.metadata_rows(self._conn, int(row["id"]))):
            raise self._damaged(f"measurement {name!r}", "its catalogue entry (name, description, "
                                "metadata, source file details or counts) does not match its checksum")
        return row

    def _not_found(self, name: str) -> NotFoundError:
        return NotFoundError(f"{self.path}: no measurement named {name!r}{_suggest(name, self.names())}")

    def load(self, name: str) -> Measurement:
        """The stored measurement, arrays decoded and checked against their checksums."""
        return self.load_identified(name)[0]

    def load_identified(self, name: str) -> tuple[Measurement, Identity]:
        """The stored measurement and its identity, read from one snapshot of the store (a
        concurrent replace is seen whole or not at all); :meth:`save_fit` takes the identity."""
        with self._snapshot():
            row = self._checked_row(name)
            what = f"measurement {name!r}"
            blobs, array_rows = self._decode_rows(self._array_cursor(int(row["id"])), what)
            _check_shapes(blobs, row["n_samples"], row["n_channels"],
                          lambda detail: self._damaged(what, detail))
            m = Measurement(
                name=row["name"], angles=blobs["angles"], values=blobs["values"], valid=blobs["valid"],
                channels=self._channels(row), source=_source(row), metadata=self.metadata(name),
                description=row["description"], grid=row["grid"], weights=blobs.get("weights"),
                **_frame(row),
            )
            return m, Identity.of(row, array_rows)

    def identity(self, name: str) -> Identity:
        with self._snapshot():
            row = self._measurement_row(name)
            return Identity.of(row, self._array_rows(int(row["id"])))

    def _array_rows(self, mid: int) -> list[sqlite3.Row]:
        """A measurement's array rows as :func:`_digest` reads them: the bytes only of a row without
        its own checksum (none since schema v4 fills them), so checking a fit's measurement before
        saving the fit reads a few hundred bytes, not the arrays (100 MB for a MERL measurement)."""
        if self.version < schema.CHECKSUM_VERSION:  # read as it is (a read-only open of an old store)
            return self._array_cursor(mid).fetchall()
        return self._conn.execute(
            "SELECT name, dtype, shape, codec, sha256, CASE WHEN sha256 IS NULL THEN data END AS data"
            " FROM sample_arrays WHERE measurement_id = ? ORDER BY name", (mid,)).fetchall()

    def _array_cursor(self, mid: int) -> Iterable[sqlite3.Row]:
        """A measurement's array rows in name order, read as they are iterated."""
        return self._conn.execute("SELECT * FROM sample_arrays WHERE measurement_id = ? ORDER BY name",
                                  (mid,))

    def _decode_rows(self, rows: Iterable[sqlite3.Row], what: str) -> tuple[dict[str, np.ndarray],
                                                                           list[sqlite3.Row]]:
        """Array rows decoded and checked, each on a thread as soon as it is read (zlib and sha256
        release the GIL: a MERL-sized measurement inflates on every core while the next row is
        read); the rows come back too. Damage is raised for the first damaged row in row order."""
        with ThreadPoolExecutor(max_workers=DECODE_THREADS, thread_name_prefix="brdfdb-decode") as pool:
            pending = [(r, pool.submit(self._decode, r, f"{what}: array {r['name']!r}")) for r in rows]
            return {r["name"]: done.result() for r, done in pending}, [r for r, _ in pending]

    @contextmanager
    def _snapshot(self) -> Iterator[None]:
        """A read transaction: every query inside sees the same state of the store (WAL)."""
        if self._conn.in_transaction:
            yield
            return
        self._conn.execute("BEGIN DEFERRED")
        try:
            yield
        finally:
            _rollback(self._conn)  # nothing was written: ending the read is all it does

    def _decode(self, r: sqlite3.Row, what: str) -> np.ndarray:
        """One array row decoded; damage is a StoreError naming ``what``."""
        sha = r["sha256"] if self.version >= schema.CHECKSUM_VERSION else None
        try:
            if sha is None and self.version >= schema.CHECKSUM_VERSION:
                raise arrays.DamagedArrayError("its checksum is missing")
            return arrays.decode(r["dtype"], r["shape"], r["codec"], r["data"], sha)
        except arrays.DamagedArrayError as exc:
            raise self._damaged(what, exc) from None

    def _damaged(self, what: str, detail: object) -> StoreError:
        """``what`` is damaged, and what to do about it."""
        todo = ("fit the measurement again with --refit" if what.startswith("fit") else
                "ingest its file again with --replace, or restore the store from a backup")
        return DamagedStoreError(f"{self.path}: {what} is damaged: {detail}; {todo} "
                                 "(brdfdb check-store lists all damage)", what, str(detail))

    def _channels(self, row: sqlite3.Row) -> Channels:
        wl = row["wavelengths_nm"]
        return Channels(names=tuple(self._channel_names(row)), rgb_space=row["rgb_space"],
                        wavelengths_nm=None if wl is None else tuple(json.loads(wl)))

    def _channel_names(self, row: sqlite3.Row | dict[str, Any]) -> list[str]:
        text = row["channel_names"]
        if self.version < schema.CHECKSUM_VERSION:  # comma-joined before v4
            wl = row["wavelengths_nm"]
            return schema.old_channel_names(row["channel_kind"], text, row["n_channels"],
                                            None if wl is None else json.loads(wl))
        try:
            names = json.loads(text)
        except (TypeError, ValueError):
            names = None
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise self._damaged(f"measurement {row['name']!r}", "its channel names are not a JSON list")
        return names

    def metadata(self, name: str) -> dict[str, str]:
        row = self._checked_row(name)
        return {r["key"]: r["value"] for r in self._conn.execute(
            "SELECT key, value FROM metadata WHERE measurement_id = ? ORDER BY ord", (row["id"],))}

    def source_bytes(self, name: str) -> bytes | None:
        """The bytes of the file a measurement was read from (None if it came from no file),
        checked against the sha256 they are stored under."""
        sha = self._measurement_row(name)["sha256"]
        if self.version < 2:  # sources came with v2
            return None
        row = self._conn.execute("SELECT size, codec, data FROM sources WHERE sha256 = ?", (sha,)).fetchone()
        if row is None:
            return None
        what = f"the stored source file of measurement {name!r}"
        try:
            data = arrays.unpack(row["codec"], row["data"], row["size"])
            if hashlib.sha256(data).hexdigest() != sha:
                raise arrays.DamagedArrayError("its bytes do not match their sha256")
        except arrays.DamagedArrayError as exc:
            raise self._damaged(what, exc) from None
        return data

    def names(self) -> list[str]:
        return [r[0] for r in self._conn.execute("SELECT name FROM measurements ORDER BY name")]

    def summaries(self) -> list[CatalogueEntry]:
        """One catalogue entry per measurement, with its fit count, for listings."""
        rows = self._conn.execute(
            "SELECT m.*, (SELECT COUNT(*) FROM fits f WHERE f.measurement_id = m.id) AS n_fits"
            " FROM measurements m ORDER BY m.name")
        return [self._catalogue_entry(dict(r)) for r in rows]

    def _catalogue_entry(self, row: dict[str, Any]) -> CatalogueEntry:
        """A row written before schema v3 (or opened read-only before migrating) gets its masked
        sample counts from the stored validity mask."""
        if row.get("n_masked_samples") is None or row.get("n_partly_masked") is None:
            r = self._conn.execute("SELECT * FROM sample_arrays WHERE measurement_id = ? AND name = 'valid'",
                                   (row["id"],)).fetchone()
            if r is None:
                raise self._damaged(f"measurement {row['name']!r}", "its array 'valid' is missing")
            valid = self._decode(r, f"measurement {row['name']!r}: array 'valid'")
            row["n_masked_samples"], row["n_partly_masked"] = masked_sample_counts(valid)
        wl = row["wavelengths_nm"]
        return CatalogueEntry.from_row(row, self._channel_names(row), None if wl is None else json.loads(wl))

    def summary(self, name: str) -> CatalogueEntry:
        for s in self.summaries():
            if s.name == name:
                return s
        raise self._not_found(name)

    def remove(self, name: str) -> None:
        """Delete a measurement with its fits (one transaction)."""
        with self.transaction() as conn:
            if conn.execute("DELETE FROM measurements WHERE name = ?", (name,)).rowcount == 0:
                raise self._not_found(name)
            _drop_orphan_sources(conn)

    # -- fits ---------------------------------------------------------------------------------
    def save_fit(self, name: str, record: FitRecord | Mapping[str, Any], fit_arrays: dict[str, np.ndarray],
                 *, replace: bool = True, keep_same: bool = False, fitted: Identity | None = None) -> int:
        """Store one fit record and its arrays in one transaction; returns the fit id.

        A measurement holds one fit per model, metric and bands. A fit's natural key adds its
        options hash (:func:`brdfdb.records.fit.options_hash`). Saving the very record stored
        already is a no-op (its id is returned, nothing written), and so is saving any fit whose
        natural key is stored already when ``keep_same`` (a retried task, a second batch: the
        first one saved is kept). Otherwise a stored fit in the slot is replaced (``replace``)
        or refused.

        A record given in its JSON form (a mapping, as :meth:`FitRecord.to_json` writes it) is read
        with :meth:`FitRecord.from_json` first, so the store holds only records it can read back.
        ``fitted`` is the identity of the measurement the fit was made from (from
        :meth:`load_identified`): if ``name`` is another measurement now (replaced, or removed
        and ingested again), or gone, the fit is refused.
        """
        record = FitRecord.of(record)
        as_json = record.to_json()
        text = json.dumps(as_json, allow_nan=False)  # a NaN parameter is never stored
        bands = ",".join(str(b) for b in record.bands or [])
        options = options_hash(as_json)
        with self.transaction() as conn:
            mid = self._fit_target(name, fitted)
            key = (mid, record.model, record.metric, bands)
            old = conn.execute(
                "SELECT * FROM fits WHERE measurement_id=? AND model=? AND metric=? AND bands=?", key,
            ).fetchone()
            if old is not None and (old["record"] == text or (keep_same and old["options_hash"] == options)):
                return int(old["id"])  # the same fit: saved once
            if old is not None and not replace:
                raise StoreError(f"{self.path}: {name!r} has a {record.model} fit already (use --refit)")
            if old is not None:
                conn.execute("DELETE FROM fits WHERE id = ?", (old[0],))
            cur = conn.execute(
                "INSERT INTO fits (measurement_id, model, metric, bands, error, wall_time_s, ns_per_sample,"
                " n_evals, created_at, record, options_hash) VALUES (?,?,?,?,?,?,?,?,?,?,?) RETURNING id",
                (*key, _finite_or_none(record.error), _finite_or_none(record.wall_time_s),
                 _finite_or_none(record.ns_per_sample), record.n_evals, _now(), text, options))
            fit_id = int(cur.fetchone()[0])
            for aname, value in fit_arrays.items():
                _insert_array(conn, "fit_arrays", fit_id, aname, value)
        return fit_id

    def _fit_target(self, name: str, fitted: Identity | None) -> int:
        """The id of the measurement a fit of ``name`` is saved onto (inside the transaction)."""
        row = self._conn.execute("SELECT * FROM measurements WHERE name = ?", (name,)).fetchone()
        if fitted is None:
            if row is None:
                raise self._not_found(name)
            return int(row["id"])
        if row is None:
            raise StoreError(f"{name} was removed while it was being fitted; fit not saved")
        if Identity.of(row, self._array_rows(int(row["id"]))) != fitted:
            raise StoreError(f"{name} was replaced while it was being fitted; fit not saved; rerun "
                             "the fit (it is of the data read before the replace)")
        return fitted.id

    def fits(self, name: str) -> list[FitRecord]:
        """The fit records of a measurement (each with its ``id``), oldest first."""
        mid = self._measurement_row(name)["id"]
        rows = self._conn.execute("SELECT id, record FROM fits WHERE measurement_id = ? ORDER BY id", (mid,))
        return [self._record(r["id"], r["record"], name) for r in rows]

    def _record(self, fit_id: int, text: str, name: str) -> FitRecord:
        what = f"fit {fit_id} of {name!r}"
        try:
            record = json.loads(text)
        except (TypeError, ValueError):
            record = None
        if not isinstance(record, dict):
            raise self._damaged(what, "its record is not a JSON object")
        try:
            return FitRecord.from_json(record, fit_id=int(fit_id))
        except (BrdfdbError, TypeError, ValueError, AttributeError) as exc:
            raise self._damaged(what, f"its record cannot be read ({exc})") from None

    def fit_arrays(self, fit_id: int) -> dict[str, np.ndarray]:
        """The arrays of one fit (chains, samples), checked against their checksums."""
        rows = self._conn.execute("SELECT * FROM fit_arrays WHERE fit_id = ?", (fit_id,))
        return self._decode_rows(rows, f"fit {fit_id}")[0]

    def integrity_check(self) -> str:
        return str(self._conn.execute("PRAGMA integrity_check").fetchone()[0])

    # -- checking -----------------------------------------------------------------------------
    def verify(self) -> StoreCheck:
        """Read the whole store: SQLite's own checks, then every measurement, array, source file
        and fit record as the commands read them; each damaged part is one problem line."""
        check = StoreCheck()
        self._check_sqlite(check)
        check.arrays = self._conn.execute("SELECT (SELECT COUNT(*) FROM sample_arrays) + "
                                          "(SELECT COUNT(*) FROM fit_arrays)").fetchone()[0]
        if self.version < schema.CHECKSUM_VERSION:
            check.unchecked_arrays = check.arrays
        for name in self.names():
            check.measurements += 1
            self._check_part(check, lambda n=name: self.load(n))
            if self._check_part(check, lambda n=name: self.source_bytes(n)) is not None:
                check.sources += 1
            self._check_part(check, lambda n=name: self.batches(n))
            for fit_id in [r[0] for r in self._conn.execute(
                    "SELECT f.id FROM fits f JOIN measurements m ON m.id = f.measurement_id WHERE m.name = ?",
                    (name,))]:
                check.fits += 1
                self._check_part(check, lambda i=fit_id, n=name: self._fit_record(i, n))
                self._check_part(check, lambda i=fit_id: self.fit_arrays(i))
        return check

    def _check_sqlite(self, check: StoreCheck) -> None:
        try:
            rows = self._conn.execute(f"PRAGMA integrity_check({SQLITE_PROBLEMS_SHOWN})").fetchall()
            lines = [line for r in rows for line in str(r[0]).splitlines() if line != "ok"]
            check.problems += [f"SQLite: {line}" for line in lines[:SQLITE_PROBLEMS_SHOWN]]
            for table, rowid, parent, _ in self._conn.execute("PRAGMA foreign_key_check").fetchall():
                check.problems.append(f"SQLite: row {rowid} of {table} refers to a missing row of {parent}")
        except StoreError as exc:
            check.problems.append(f"SQLite: {str(exc).removeprefix(f'{self.path}: ')}")

    def _check_part(self, check: StoreCheck, read: Callable[[], _T]) -> _T | None:
        try:
            return read()
        except DamagedStoreError as exc:
            check.problems.append(f"{exc.what}: {exc.detail}")
        except StoreError as exc:  # SQLite found the damage (a malformed page)
            check.problems.append(str(exc).removeprefix(f"{self.path}: ").split("; ")[0])
        return None

    def _fit_record(self, fit_id: int, name: str) -> FitRecord:
        row = self._conn.execute("SELECT record FROM fits WHERE id = ?", (fit_id,)).fetchone()
        return self._record(fit_id, row["record"], name)


def _open_read_only(path: Path) -> tuple[sqlite3.Connection, int]:
    """A read-only connection to a store (never a write, not even a migration) and its version."""
    _check_path(path, read_only=True)
    conn = _connect(path, True)
    try:
        ident = _retry_locked(lambda: schema.recognise(conn))
        if ident.kind == "empty":
            raise StoreError(f"{path}: an empty file, not a brdfdb store (brdfdb ingest FILES --store {path} "
                             "makes one)")
        _require_parts(conn, path, ident.version)
        conn.execute("PRAGMA foreign_keys = ON")
        return conn, ident.version
    except BaseException:
        conn.close()
        raise


def _open_read_write(path: Path) -> tuple[sqlite3.Connection, int]:
    """A connection to a store, created if need be, recognised before anything is written, migrated."""
    _check_path(path, read_only=False)
    if path.exists() and path.stat().st_size > 0:
        probe = _connect(path, True)  # an existing file is read first: another program's is left as it is
        try:
            _retry_locked(lambda: schema.recognise(probe))
        finally:
            probe.close()
    conn = _connect(path, False)
    try:
        conn.execute("PRAGMA foreign_keys = ON")
        if _retry_locked(lambda: conn.execute("PRAGMA journal_mode").fetchone()[0]).lower() != "wal":
            _retry_locked(lambda: conn.execute("PRAGMA journal_mode = WAL"))
        if conn.execute("PRAGMA application_id").fetchone()[0] == 0 and schema.table_columns(conn):
            _retry_locked(lambda: schema.stamp(conn))
        version = _retry_locked(lambda: schema.migrate(conn))
        _require_parts(conn, path, version)
        conn.execute(f"PRAGMA journal_size_limit = {WAL_SIZE_LIMIT_BYTES}")
        return conn, version
    except BaseException:
        conn.close()
        raise


def _check_path(path: Path, read_only: bool) -> None:
    if path.is_dir():
        raise StoreError(f"{path}: is a directory, expected a store file "
                         f"(for example {path / 'brdfdb.sqlite'})")
    try:
        mode = path.stat().st_mode  # what the name leads to: a link the user named is followed
    except OSError:
        mode = None
    if mode is not None and not stat.S_ISREG(mode):  # a FIFO hangs SQLite's open; devices lie
        kind = ("a FIFO" if stat.S_ISFIFO(mode) else "a socket" if stat.S_ISSOCK(mode) else
                "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "not a regular file")
        raise StoreError(f"{path}: is {kind}, not a store file; nothing was read or written")
    for suffix in ("-wal", "-shm", "-journal"):  # SQLite would write these through a planted link
        side = path.with_name(path.name + suffix)
        if side.is_symlink():
            raise StoreError(f"{side}: is a symbolic link; a store's log files are its own, and brdfdb "
                             "opens no store through a linked one; remove the link (nothing was read or "
                             "written)")
    if read_only and not path.exists():
        raise StoreError(f"{path}: no such store")
    if not read_only and not path.parent.exists():
        raise StoreError(f"{path}: folder {path.parent} does not exist")


def _require_parts(conn: sqlite3.Connection, path: Path, version: int) -> None:
    missing = schema.missing_parts(conn, version)
    if missing:
        raise StoreError(f"{path}: the store is damaged: {', '.join(missing[:4])} missing; restore it from "
                         "a backup (sqlite3's .recover may save part of it)")


def _writable(path: Path) -> bool:
    return os.access(path.parent, os.W_OK) and (not path.exists() or os.access(path, os.W_OK))


def _connect(path: Path, read_only: bool) -> sqlite3.Connection:
    """A connection: ``mode=ro`` when ``read_only`` (``immutable`` where that cannot open a WAL
    store: a read-only medium), else ``mode=rwc``."""
    try:
        if not read_only:
            return _sqlite_connect(path, "rwc")
        conn = _sqlite_connect(path, "ro")
        try:
            _retry_locked(lambda: conn.execute("PRAGMA schema_version").fetchone())  # opens the WAL index
            return conn
        except sqlite3.Error as exc:
            conn.close()
            if "unable to open" not in str(exc) or not path.exists():
                raise
        # SQLite needs to create the -shm (and -wal) files to read a WAL store; in a folder it
        # may not write, only an immutable open reads it. That is exact only with no log left.
        wal = path.with_name(path.name + "-wal")
        if wal.exists() and wal.stat().st_size > 0:
            raise StoreError(f"{path}: cannot be read here: its write-ahead log {wal.name} holds changes not "
                             "yet merged into it, and its folder cannot be written; copy the store together "
                             f"with {wal.name} to a writable folder and read it there")
        conn = _sqlite_connect(path, "ro&immutable=1")
        conn.execute("PRAGMA schema_version").fetchone()
        return conn
    except sqlite3.OperationalError as exc:
        raise StoreError(f"{path}: cannot open store: {exc}") from None


def _sqlite_connect(path: Path, mode: str) -> sqlite3.Connection:
    uri = f"{path.resolve().as_uri()}?mode={mode}"
    conn = sqlite3.connect(uri, uri=True, isolation_level=None, timeout=BUSY_TIMEOUT_MS / 1000,
                           factory=_Connection)
    conn.row_factory = sqlite3.Row
    conn.execute(f"PRAGMA busy_timeout = {BUSY_TIMEOUT_MS}")
    return conn


class _Connection(sqlite3.Connection):
    """A connection whose cursors report a damaged store file as a one-line StoreError."""

    store_path: Path | None = None  # set once the store is open

    def execute(self, sql: str, parameters: Any = ()) -> sqlite3.Cursor:
        return self.cursor(_Cursor).execute(sql, parameters)

    def executemany(self, sql: str, parameters: Any) -> sqlite3.Cursor:
        return self.cursor(_Cursor).executemany(sql, parameters)


class _Cursor(sqlite3.Cursor):
    """SQLite may notice damage at any step of a query, not only when it starts."""

    def execute(self, sql: str, parameters: Any = ()) -> sqlite3.Cursor:
        return _guard(self, super().execute, sql, parameters)

    def executemany(self, sql: str, parameters: Any) -> sqlite3.Cursor:
        return _guard(self, super().executemany, sql, parameters)

    def fetchone(self) -> Any:
        return _guard(self, super().fetchone)

    def fetchall(self) -> list[Any]:
        return _guard(self, super().fetchall)

    def __next__(self) -> Any:
        return _guard(self, super().__next__)


def _guard(cur: sqlite3.Cursor, op: Callable[..., _T], *args: Any) -> _T:
    try:
        return op(*args)
    except sqlite3.DatabaseError as exc:
        # Exactly DatabaseError: SQLITE_CORRUPT / SQLITE_NOTADB. Its subclasses (locks, a full
        # disk, constraints) are handled where they can happen.
        path = getattr(cur.connection, "store_path", None)
        text = str(exc)
        missing = isinstance(exc, sqlite3.OperationalError) and ("no such table" in text
                                                                 or "no such column" in text)
        if (type(exc) is sqlite3.DatabaseError or missing) and path is not None:
            raise StoreError(f"{path}: the store file is damaged ({exc}); restore it from a backup "
                             "(sqlite3's .recover may save part of it)") from None
        raise


def _is_locked(exc: sqlite3.Error) -> bool:
    text = str(exc)
    return "locked" in text or "busy" in text


def _retry_locked(op: Callable[[], _T]) -> _T:
    """``op()``, again with backoff while SQLite reports the store locked, up to LOCK_WAIT_S.

    SQLite's busy handler covers most waits, but some lock conflicts return at once (a change
    of journal mode, WAL recovery by another process); those are retried here.
    """
    delay, end = BACKOFF_FIRST_S, time.monotonic() + LOCK_WAIT_S
    while True:
        try:
            return op()
        except sqlite3.OperationalError as exc:
            if not _is_locked(exc) or time.monotonic() + delay > end:
                raise
        time.sleep(delay * (1.0 + random.random()))
        delay = min(2.0 * delay, BACKOFF_MAX_S)


def _rollback(conn: sqlite3.Connection) -> None:
    """Roll back what is left of a transaction; a failed COMMIT may have ended it already."""
    if conn.in_transaction:
        # if this fails too the connection is unusable; SQLite undoes the transaction on next open
        with contextlib.suppress(sqlite3.Error):
            conn.execute("ROLLBACK")


def _release_wal(conn: sqlite3.Connection) -> None:
    """After a failed write: give back the disk space the write-ahead log took for it.

    The log keeps its size after a rollback; on a full disk that space is what the next
    command needs. A TRUNCATE checkpoint empties it when no reader holds it (readers are not
    waited for: the busy timeout is lifted for this one call).
    """
    with contextlib.suppress(sqlite3.Error):
        conn.execute("PRAGMA busy_timeout = 0")
        conn.execute("PRAGMA wal_checkpoint(TRUNCATE)").fetchall()
    with contextlib.suppress(sqlite3.Error):
        conn.execute(f"PRAGMA busy_timeout = {BUSY_TIMEOUT_MS}")


def _check_shapes(blobs: dict[str, np.ndarray], n: int, c: int, damaged: Callable[[str], StoreError]) -> None:
    """A measurement's arrays agree with its catalogue row (damage otherwise)."""
    want = {"angles": ((n, 4), "f"), "values": ((n, c), "f"), "valid": ((n, c), "b"), "weights": ((n,), "f")}
    for name in ("angles", "values", "valid"):
        if name not in blobs:
            raise damaged(f"its array {name!r} is missing")
    for name, (shape, kind) in want.items():
        if name in blobs and (blobs[name].shape != shape or blobs[name].dtype.kind != kind):
            raise damaged(f"its array {name!r} is {blobs[name].dtype} {blobs[name].shape}, expected {shape}")


def _finite_or_none(value: float | None) -> float | None:
    """A catalogue column's value: SQL has no NaN (sqlite stores it as NULL anyway)."""
    return None if value is None or not np.isfinite(value) else float(value)


def _mb(n: int) -> str:
    return f"{n / 1e6:.1f} MB"


def _wal_advice(path: Path) -> str:
    """What to do about a write-ahead log left on a full disk."""
    wal = path.with_name(path.name + "-wal")
    size = wal.stat().st_size if wal.exists() else 0
    if size < ROOM_MARGIN_BYTES:
        return ""
    return (f"; its write-ahead log {wal.name} ({_mb(size)}) still waits to be merged into the store: "
            f"free about {_mb(size)} on that disk (or move the store with its -wal file), then run the "
            "command again")


def _drop_orphan_sources(conn: sqlite3.Connection) -> None:
    conn.execute("DELETE FROM sources WHERE sha256 NOT IN (SELECT sha256 FROM measurements)")


def _insert_array(conn: sqlite3.Connection, table: str, owner_id: int, name: str, value: np.ndarray) -> None:
    """One compressed array row; ``table`` is one of our two array tables, never user input."""
    # columns: owner, name, dtype, shape, codec, data, sha256 (v4 added the last)
    conn.execute(f"INSERT INTO {table} VALUES (?,?,?,?,?,?,?)", (owner_id, name, *arrays.encode(value)))


def _store_error(path: Path, exc: sqlite3.Error) -> StoreError:
    text = str(exc)
    if "readonly" in text or "read-only" in text:
        return StoreError(f"{path}: the store is read-only; nothing was changed")
    if "full" in text:
        return StoreError(f"{path}: the disk or the store is full; nothing was changed{_wal_advice(path)}")
    if "locked" in text or "busy" in text:
        return StoreError(f"{path}: the store stayed locked by another brdfdb process; nothing was changed")
    if "disk I/O error" in text:  # e.g. a file-size limit or quota: SQLite only sees a failed write
        return StoreError(f"{path}: cannot write the store (disk I/O error: disk full, over quota or "
                          "failing); nothing was changed")
    return StoreError(f"{path}: store error: {text}; nothing was changed")


#: The catalogue columns an appended batch changes (in the order of append_samples' UPDATE).
_APPENDED_COLUMNS = ("n_samples", "n_masked", "theta_i_min_deg", "theta_i_max_deg", "theta_o_min_deg",
                     "theta_o_max_deg", "n_masked_samples", "n_partly_masked")


def _digest(array_rows: list[sqlite3.Row]) -> str:
    """sha256 over stored array rows (name, dtype, shape, codec, bytes; in name order).

    A row with its own checksum (schema v4: sha256 of its description and bytes, checked on every
    decode) enters by that checksum, so a load hashes its bytes once, not twice.
    """
    h = hashlib.sha256()
    for r in sorted(array_rows, key=lambda r: r["name"]):
        for part in (r["name"], r["dtype"], r["shape"], r["codec"]):
            h.update(part.encode() + b"\0")
        own = r["sha256"] if "sha256" in r.keys() else None  # noqa: SIM118 (a Row iterates values)
        if own:
            h.update(b"row sha256 " + str(own).encode())
        else:
            h.update(len(r["data"]).to_bytes(8, "little"))
            h.update(r["data"])
    return h.hexdigest()


def _catalogue(m: Measurement) -> dict[str, Any]:
    """The measurements row of ``m``, but its ingest time."""
    ti0, ti1, to0, to1 = m.theta_range_deg()
    ch = m.channels
    masked, partly = masked_sample_counts(m.valid)
    return {
        "name": m.name, "description": m.description, "source_file": m.source.file_name,
        "format": m.source.format, "sha256": m.source.sha256, "grid": m.grid, "n_samples": m.n_samples,
        "n_channels": len(ch), "n_masked": m.n_masked, "channel_kind": ch.kind,
        "channel_names": json.dumps(list(ch.names)), "rgb_space": ch.rgb_space,
        "wavelengths_nm": None if ch.wavelengths_nm is None else json.dumps(list(ch.wavelengths_nm)),
        "value_semantics": m.source.value_semantics, "angle_unit": m.source.angle_unit,
        "angle_unit_stated": int(m.source.angle_unit_stated), "theta_i_min_deg": ti0,
        "theta_i_max_deg": ti1, "theta_o_min_deg": to0, "theta_o_max_deg": to1,
        "n_masked_samples": masked, "n_partly_masked": partly,
        "isotropic": int(m.isotropic), "isotropy_basis": m.isotropy_basis, "tangent_phi_rad": m.tangent_phi,
    }


def _frame(row: sqlite3.Row) -> dict[str, Any]:
    """The Measurement fields of a row's surface frame; a row written before they were recorded
    (NULL, or a read-only store older than the step) is isotropic, as everything was read then."""
    keys = row.keys()
    if "isotropic" not in keys or row["isotropic"] is None:
        return {"isotropic": True, "isotropy_basis": "unrecorded", "tangent_phi": 0.0}
    return {"isotropic": bool(row["isotropic"]), "isotropy_basis": row["isotropy_basis"],
            "tangent_phi": float(row["tangent_phi_rad"])}


def _source(row: sqlite3.Row) -> SourceInfo:
    return SourceInfo(file_name=row["source_file"], format=row["format"], sha256=row["sha256"],
                      angle_unit=row["angle_unit"], angle_unit_stated=bool(row["angle_unit_stated"]),
                      value_semantics=row["value_semantics"])


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _suggest(name: str, names: list[str]) -> str:
    import difflib

    close = difflib.get_close_matches(name, names, n=3)
    return f" (did you mean {', '.join(map(repr, close))}?)" if close else ""


