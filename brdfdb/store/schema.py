"""The store's SQL schema and its migrations; the version lives in ``PRAGMA user_version``.

A store is recognised by ``PRAGMA application_id`` (:data:`APPLICATION_ID`, set in the same
transaction that creates the tables); stores made before v4 carry none and are recognised by
their tables, then stamped. Any other SQLite file is refused untouched (:func:`recognise`).

The catalogue is plain SQL so that the ``sqlite3`` shell can query it; bulk arrays are
compressed BLOBs in their own tables (see :mod:`brdfdb.store.arrays`).
"""

from __future__ import annotations

import functools
import hashlib
import json
import sqlite3
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from brdfdb.measurement import band_name

_V1 = """
CREATE TABLE measurements (
    id INTEGER PRIMARY KEY,
    name TEXT NOT NULL UNIQUE,
    description TEXT NOT NULL DEFAULT '',
    source_file TEXT NOT NULL,
    format TEXT NOT NULL,
    sha256 TEXT NOT NULL,
    grid TEXT NOT NULL,
    ingested_at TEXT NOT NULL,
    n_samples INTEGER NOT NULL,
    n_channels INTEGER NOT NULL,
    n_masked INTEGER NOT NULL,           -- invalid (sample, channel) values; samples: v3
    channel_kind TEXT NOT NULL,          -- rgb | spectral | named
    channel_names TEXT NOT NULL,         -- comma-separated; a JSON list since v4
    rgb_space TEXT,                      -- RGB working space (linear), NULL if spectral
    wavelengths_nm TEXT,                 -- JSON list, NULL if RGB
    value_semantics TEXT NOT NULL,       -- brdf | brdf_cos_converted
    angle_unit TEXT NOT NULL,            -- unit found in (or decided from) the file
    angle_unit_stated INTEGER NOT NULL,  -- 1 if the file stated it
    theta_i_min_deg REAL, theta_i_max_deg REAL, theta_o_min_deg REAL, theta_o_max_deg REAL,
    UNIQUE (sha256, grid)
);
CREATE TABLE metadata (
    measurement_id INTEGER NOT NULL REFERENCES measurements(id) ON DELETE CASCADE,
    ord INTEGER NOT NULL,
    key TEXT NOT NULL,
    value TEXT NOT NULL,
    PRIMARY KEY (measurement_id, ord)
);
CREATE TABLE sample_arrays (
    measurement_id INTEGER NOT NULL REFERENCES measurements(id) ON DELETE CASCADE,
    name TEXT NOT NULL,
    dtype TEXT NOT NULL,
    shape TEXT NOT NULL,
    codec TEXT NOT NULL,
    data BLOB NOT NULL,
    PRIMARY KEY (measurement_id, name)
);
CREATE TABLE fits (
    id INTEGER PRIMARY KEY,
    measurement_id INTEGER NOT NULL REFERENCES measurements(id) ON DELETE CASCADE,
    model TEXT NOT NULL,
    metric TEXT NOT NULL,
    bands TEXT NOT NULL DEFAULT '',
    error REAL,
    wall_time_s REAL,
    ns_per_sample REAL,
    n_evals INTEGER,
    created_at TEXT NOT NULL,
    record TEXT NOT NULL,                -- JSON: parameters, intervals, errors, warnings, versions
    UNIQUE (measurement_id, model, metric, bands)
);
CREATE TABLE fit_arrays (
    fit_id INTEGER NOT NULL REFERENCES fits(id) ON DELETE CASCADE,
    name TEXT NOT NULL,
    dtype TEXT NOT NULL,
    shape TEXT NOT NULL,
    codec TEXT NOT NULL,
    data BLOB NOT NULL,
    PRIMARY KEY (fit_id, name)
);
CREATE INDEX fits_by_measurement ON fits (measurement_id);
"""

# v2: the source file's bytes, once per distinct sha256, so that a measurement written back to
# its own format is exact (MERL's per-channel scale is not invertible in float64) and formats
# evaluated at ingest (RGL) can be evaluated again at any direction.
_V2 = """
CREATE TABLE sources (
    sha256 TEXT PRIMARY KEY,
    size INTEGER NOT NULL,
    codec TEXT NOT NULL,
    data BLOB NOT NULL
);
"""

# v3: masked counts per sample. n_masked counts (sample, channel) values; a listing means
# samples: a sample is masked when every channel is invalid, partly masked when some are.
# NULL in rows written before v3: the store computes them from the validity mask on reading.
_V3 = """
ALTER TABLE measurements ADD COLUMN n_masked_samples INTEGER;
ALTER TABLE measurements ADD COLUMN n_partly_masked INTEGER;
"""

# v4: a checksum with every stored array (sha256 of its dtype, shape, codec and bytes: see
# arrays.checksum), checked on every load; channel names as a JSON list (a comma inside a
# name made the comma-joined form unreadable). Rows written before v4 get the checksum of the
# bytes they hold now (nothing older can tell whether those were already damaged).
_V4 = """
ALTER TABLE sample_arrays ADD COLUMN sha256 TEXT;
ALTER TABLE fit_arrays ADD COLUMN sha256 TEXT;
"""


def _v4(conn: sqlite3.Connection) -> None:
    from brdfdb.store import arrays

    for statement in _statements(_V4):
        conn.execute(statement)
    for table, owner in (("sample_arrays", "measurement_id"), ("fit_arrays", "fit_id")):
        keys = conn.execute(f"SELECT {owner}, name FROM {table}").fetchall()
        for key in keys:
            row = conn.execute(f"SELECT dtype, shape, codec, data FROM {table}"
                               f" WHERE {owner} = ? AND name = ?", tuple(key)).fetchone()
            conn.execute(f"UPDATE {table} SET sha256 = ? WHERE {owner} = ? AND name = ?",
                         (arrays.checksum(*row), *key))
    rows = conn.execute("SELECT id, channel_kind, channel_names, n_channels, wavelengths_nm"
                        " FROM measurements")
    for mid, kind, text, n, wl in rows.fetchall():
        names = old_channel_names(kind, text, n, None if wl is None else json.loads(wl))
        conn.execute("UPDATE measurements SET channel_names = ? WHERE id = ?", (json.dumps(names), mid))


def old_channel_names(kind: str, text: str, n: int, wavelengths: list[float] | None) -> list[str]:
    """Channel names from their comma-joined form (before v4).

    Where a name held a comma the pieces outnumber the channels: spectral names are rebuilt from
    the wavelengths (Channels.spectral), a single channel keeps the whole text, and otherwise the
    surplus pieces are joined back into the last name (the only reading that keeps every piece).
    """
    pieces = text.split(",")
    if len(pieces) == n or n < 1:
        return pieces
    if kind == "spectral" and wavelengths is not None and len(wavelengths) == n:
        return [band_name(float(w)) for w in wavelengths]
    if n == 1:
        return [text]
    return [*pieces[: n - 1], ",".join(pieces[n - 1:])]


# v5: a checksum of each measurement's catalogue entry (its row and its metadata rows: name,
# description, source details, channels, counts; see row_checksum), checked on every load and
# by check-store; arrays had one since v4, this text had none. Rows written before v5 get the
# checksum of what they hold now.
_V5 = """
ALTER TABLE measurements ADD COLUMN row_sha256 TEXT;
"""

#: The columns of a measurements row that its checksum covers (all but the checksum itself).
ROW_COLUMNS = ("id", "name", "description", "source_file", "format", "sha256", "grid", "ingested_at",
               "n_samples", "n_channels", "n_masked", "channel_kind", "channel_names", "rgb_space",
               "wavelengths_nm", "value_semantics", "angle_unit", "angle_unit_stated", "theta_i_min_deg",
               "theta_i_max_deg", "theta_o_min_deg", "theta_o_max_deg", "n_masked_samples",
               "n_partly_masked", "isotropic", "isotropy_basis", "tangent_phi_rad")

#: The columns of the surface-frame step (:data:`_SURFACE_FRAME`): a row's checksum covers them
#: once its table has them, so rows of older stores keep their checksums until that step runs.
FRAME_COLUMNS = ("isotropic", "isotropy_basis", "tangent_phi_rad")


def checksum_columns(present: Iterable[str]) -> tuple[str, ...]:
    """:data:`ROW_COLUMNS` less the :data:`FRAME_COLUMNS` that ``present`` lacks."""
    have = set(present)
    return tuple(c for c in ROW_COLUMNS if c not in FRAME_COLUMNS or c in have)


def row_checksum(row: sqlite3.Row | dict, metadata: list[tuple[int, str, str]]) -> str:
    """sha256 of a measurement's catalogue row (:data:`ROW_COLUMNS`) and its metadata rows
    (ord, key, value), as canonical ASCII JSON: floats in their exact shortest form."""
    doc = [[c, row[c]] for c in checksum_columns(row.keys())] + [["metadata", [list(m) for m in metadata]]]
    text = json.dumps(doc, ensure_ascii=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def metadata_rows(conn: sqlite3.Connection, measurement_id: int) -> list[tuple[int, str, str]]:
    return [tuple(r) for r in conn.execute("SELECT ord, key, value FROM metadata WHERE measurement_id = ?"
                                           " ORDER BY ord", (measurement_id,)).fetchall()]


def _columns_of(conn: sqlite3.Connection, table: str) -> set[str]:
    """The columns of ``table`` from a cursor's description: the same on every backend."""
    return {d[0] for d in conn.execute(f"SELECT * FROM {table} LIMIT 0").description}


def stamp_row(conn: sqlite3.Connection, measurement_id: int) -> None:
    """Store the checksum of a measurement's catalogue entry as it is now (in the caller's
    transaction)."""
    columns = checksum_columns(_columns_of(conn, "measurements"))
    cur = conn.execute(f"SELECT {', '.join(columns)} FROM measurements WHERE id = ?", (measurement_id,))
    values = cur.fetchone()
    row = dict(zip(columns, tuple(values), strict=True))
    conn.execute("UPDATE measurements SET row_sha256 = ? WHERE id = ?",
                 (row_checksum(row, metadata_rows(conn, measurement_id)), measurement_id))


def _v5(conn: sqlite3.Connection) -> None:
    for statement in _statements(_V5):
        conn.execute(statement)
    for (mid,) in conn.execute("SELECT id FROM measurements").fetchall():
        stamp_row(conn, mid)


# Batches appended to a measurement (``brdfdb ingest FILE --into NAME``, e.g. a filled plan of
# ``brdfdb plan``): one row per batch, in order, with the file it came from, its sha256, the
# rows of the measurement's arrays it holds and its provenance (the file's comments: the plan
# and fit it came from) as JSON. The measurement's own row stays the first batch's: its source
# file, sha256 and ingest time. A store without this table has no appended batches.
_BATCHES = """
CREATE TABLE batches (
    measurement_id INTEGER NOT NULL REFERENCES measurements(id) ON DELETE CASCADE,
    ord INTEGER NOT NULL,                -- 1, 2, ... in the order appended
    first_sample INTEGER NOT NULL,       -- its first row in the measurement's sample arrays
    n_samples INTEGER NOT NULL,
    source_file TEXT NOT NULL,
    sha256 TEXT NOT NULL,
    appended_at TEXT NOT NULL,
    record TEXT NOT NULL,                -- JSON: the file's comments (plan, fit, objective, lab notes)
    PRIMARY KEY (measurement_id, ord)
);
"""

# v7: the options part of a fit's natural key (material, model, metric, bands, options hash;
# brdfdb.records.fit.options_hash), so that a fit saved again (a retried task, a second batch)
# is recognised as the same fit. The slot stays UNIQUE (measurement_id, model, metric, bands).
# Rows whose record cannot be read keep '' (no options known: never the same as a new fit).
def _v7(conn: sqlite3.Connection) -> None:
    from brdfdb.records.fit import options_hash

    conn.execute("ALTER TABLE fits ADD COLUMN options_hash TEXT NOT NULL DEFAULT ''")
    for fit_id, text in conn.execute("SELECT id, record FROM fits").fetchall():
        try:
            record = json.loads(text)
        except (TypeError, ValueError):
            continue
        if isinstance(record, dict):
            conn.execute("UPDATE fits SET options_hash = ? WHERE id = ?", (options_hash(record), fit_id))


# The surface frame of a measurement (anisotropic data, issue 14): whether its values depend on
# phi_o - phi_i only (isotropic 0/1), how that was decided (Measurement.isotropy_basis) and the
# azimuth of its tangent in its own angles (radians). Rows written before get what their format
# tells (MERL: isotropic; RGL: the reader's "isotropic" metadata), the others NULL, loaded as
# isotropic with basis "unrecorded" (every measurement was read as isotropic then); every row is
# stamped again since its checksum now covers these columns. Self-contained: renumber freely.
_SURFACE_FRAME = """
ALTER TABLE measurements ADD COLUMN isotropic INTEGER;
ALTER TABLE measurements ADD COLUMN isotropy_basis TEXT;
ALTER TABLE measurements ADD COLUMN tangent_phi_rad REAL;
"""
_SURFACE_FRAME_FILL = """
UPDATE measurements SET isotropic = 1, isotropy_basis = 'format', tangent_phi_rad = 0.0
    WHERE format = 'merl';
UPDATE measurements SET isotropic = (SELECT CASE m.value WHEN 'False' THEN 0 ELSE 1 END FROM metadata m
        WHERE m.measurement_id = measurements.id AND m.key = 'isotropic'),
    isotropy_basis = 'format', tangent_phi_rad = 0.0
    WHERE format = 'rgl' AND EXISTS (SELECT 1 FROM metadata m WHERE m.measurement_id = measurements.id
        AND m.key = 'isotropic' AND m.value IN ('True', 'False'));
"""


def _surface_frame(conn: sqlite3.Connection) -> None:
    have = _columns_of(conn, "measurements")
    for statement, column in zip(_statements(_SURFACE_FRAME), FRAME_COLUMNS, strict=True):
        if column not in have:  # a store whose user_version was set back by hand has them
            conn.execute(statement)
    for statement in _statements(_SURFACE_FRAME_FILL):
        conn.execute(statement)
    for (mid,) in conn.execute("SELECT id FROM measurements").fetchall():
        stamp_row(conn, mid)


Step = str | Callable[[sqlite3.Connection], None]

#: migrations[k] takes a store from user_version k to k + 1.
MIGRATIONS: tuple[Step, ...] = (_V1, _V2, _V3, _v4, _v5, _BATCHES, _v7, _surface_frame)
SCHEMA_VERSION = len(MIGRATIONS)

#: ``PRAGMA application_id`` of a brdfdb store: "BRDF" in ASCII.
APPLICATION_ID = 0x42524446

#: The first version whose arrays carry checksums and whose channel names are JSON.
CHECKSUM_VERSION = 4
#: The first version with the ``batches`` table (samples appended to a measurement).
BATCHES_VERSION = MIGRATIONS.index(_BATCHES) + 1
#: The first version whose catalogue rows carry checksums.
ROW_CHECKSUM_VERSION = 5
#: The first version whose fits carry the options hash of their natural key.
NATURAL_KEY_VERSION = MIGRATIONS.index(_v7) + 1
#: The first version whose measurements record their surface frame (isotropy, tangent).
SURFACE_FRAME_VERSION = MIGRATIONS.index(_surface_frame) + 1


class NotAStoreError(Exception):
    """An SQLite file that is not a brdfdb store (the message says what it is)."""


class NewerStoreError(Exception):
    """A store written by a newer brdfdb."""


@dataclass(frozen=True)
class Identity:
    """What an SQLite file is: ``empty`` (no tables: a new store), ``store`` or ``unstamped``
    (a brdfdb store made before application ids), at schema ``version``."""

    kind: str
    version: int


def recognise(conn: sqlite3.Connection) -> Identity:
    """Whether ``conn`` holds a brdfdb store, reading only (raises NotAStoreError, NewerStoreError)."""
    app_id, version, tables = _read_identity(conn)
    if app_id not in (0, APPLICATION_ID):
        raise NotAStoreError(f"an SQLite database of another program (application id {app_id:#010x})")
    if not tables and version == 0:
        return Identity("empty", 0)
    if version > SCHEMA_VERSION and app_id == APPLICATION_ID:
        raise NewerStoreError(f"written by a newer brdfdb (schema version {version}; this brdfdb knows "
                              f"up to {SCHEMA_VERSION}): upgrade brdfdb to use it")
    if app_id == APPLICATION_ID:
        return Identity("store", version)
    if 1 <= version <= SCHEMA_VERSION and _looks_like(tables, expected_columns(version)):
        return Identity("unstamped", version)
    shown = ", ".join(sorted(tables)[:5]) + (", ..." if len(tables) > 5 else "")
    raise NotAStoreError(f"an SQLite database of another program (user_version {version}, "
                         f"tables {shown or 'none'})")


def _read_identity(conn: sqlite3.Connection) -> tuple[int, int, dict[str, set[str]]]:
    """Application id, user_version and tables, read from one snapshot of the file.

    Read statement by statement, another process creating the store in between would show its
    tables with the id and version from before its commit: another program's database, seemingly.
    """
    if conn.in_transaction:  # a caller's transaction (a migration under its write lock)
        return _identity_parts(conn)
    conn.execute("BEGIN")
    try:
        return _identity_parts(conn)
    finally:
        conn.execute("ROLLBACK")  # a read: nothing to commit (and no COMMIT that counts as a write)


def _identity_parts(conn: sqlite3.Connection) -> tuple[int, int, dict[str, set[str]]]:
    return (conn.execute("PRAGMA application_id").fetchone()[0],
            conn.execute("PRAGMA user_version").fetchone()[0], table_columns(conn))


def _looks_like(tables: dict[str, set[str]], expected: dict[str, set[str]]) -> bool:
    return all(name in tables and cols <= tables[name] for name, cols in expected.items())


def missing_parts(conn: sqlite3.Connection, version: int,
                  tables: dict[str, set[str]] | None = None) -> list[str]:
    """Tables and columns that a store of ``version`` must have and this one lacks (``tables``:
    the store's tables and columns, if not read from an SQLite ``conn``)."""
    tables = table_columns(conn) if tables is None else tables
    out = []
    for name, cols in expected_columns(version).items():
        if name not in tables:
            out.append(f"table {name}")
        else:
            out += [f"column {name}.{c}" for c in sorted(cols - tables[name])]
    return out


def table_columns(conn: sqlite3.Connection) -> dict[str, set[str]]:
    names = [r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'"
                                        " AND name NOT LIKE 'sqlite_%'").fetchall()]
    return {n: {r[0] for r in conn.execute("SELECT name FROM pragma_table_info(?)", (n,)).fetchall()}
            for n in names}


@functools.cache
def expected_columns(version: int) -> dict[str, frozenset[str]]:
    """The tables and columns of a store at ``version``: the migrations run on an empty database."""
    conn = sqlite3.connect(":memory:")
    try:
        for step in MIGRATIONS[:version]:
            _apply(conn, step)
        return {k: frozenset(v) for k, v in table_columns(conn).items()}
    finally:
        conn.close()


def _apply(conn: sqlite3.Connection, step: Step) -> None:
    if callable(step):
        step(conn)
    else:
        for statement in _statements(step):
            conn.execute(statement)


def migrate(conn: sqlite3.Connection) -> int:
    """Bring the schema up to SCHEMA_VERSION, one transaction per step; returns the version.

    A new store (no tables) gets its application id in the transaction that creates its tables,
    so that no other process ever sees brdfdb tables without it.
    """
    version = conn.execute("PRAGMA user_version").fetchone()[0]
    if version > SCHEMA_VERSION:
        raise NewerStoreError(f"written by a newer brdfdb (schema version {version}; this brdfdb knows "
                              f"up to {SCHEMA_VERSION}): upgrade brdfdb to use it")
    while version < SCHEMA_VERSION:
        conn.execute("BEGIN IMMEDIATE")
        try:
            # Read again under the write lock: another process may have migrated meanwhile
            # (two commands opening a new store at once).
            if conn.execute("PRAGMA user_version").fetchone()[0] == version:
                if version == 0:
                    recognise(conn)  # still empty under the lock (raises if not)
                    conn.execute(f"PRAGMA application_id = {APPLICATION_ID}")
                _apply(conn, MIGRATIONS[version])
                conn.execute(f"PRAGMA user_version = {version + 1}")
            conn.execute("COMMIT")
        except BaseException:
            conn.execute("ROLLBACK")
            raise
        version = conn.execute("PRAGMA user_version").fetchone()[0]
    return version


def stamp(conn: sqlite3.Connection) -> None:
    """Give a store made before application ids its id (one transaction)."""
    conn.execute("BEGIN IMMEDIATE")
    try:
        if conn.execute("PRAGMA application_id").fetchone()[0] == 0:
            recognise(conn)
            conn.execute(f"PRAGMA application_id = {APPLICATION_ID}")
        conn.execute("COMMIT")
    except BaseException:
        conn.execute("ROLLBACK")
        raise


def _statements(script: str) -> list[str]:
    """Split a migration script into statements (no semicolons inside our literals)."""
    lines = [line.split("--", 1)[0] for line in script.splitlines()]
    return [s.strip() for s in "\n".join(lines).split(";") if s.strip()]
