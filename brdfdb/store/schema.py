"""The store's SQL schema and its migrations; the version lives in ``PRAGMA user_version``.

The catalogue is plain SQL so that the ``sqlite3`` shell can query it; bulk arrays are
compressed BLOBs in their own tables (see :mod:`brdfdb.store.arrays`).
"""

from __future__ import annotations

import sqlite3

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
    channel_names TEXT NOT NULL,         -- comma-separated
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

#: migrations[k] takes a store from user_version k to k + 1.
MIGRATIONS: tuple[str, ...] = (_V1, _V2, _V3)
SCHEMA_VERSION = len(MIGRATIONS)


def migrate(conn: sqlite3.Connection) -> int:
    """Bring the schema up to SCHEMA_VERSION, one transaction per step; returns the version."""
    version = conn.execute("PRAGMA user_version").fetchone()[0]
    if version > SCHEMA_VERSION:
        raise RuntimeError(f"store schema version {version} is newer than this brdfdb ({SCHEMA_VERSION})")
    while version < SCHEMA_VERSION:
        conn.execute("BEGIN IMMEDIATE")
        try:
            # Read again under the write lock: another process may have migrated meanwhile
            # (two commands opening a new store at once).
            if conn.execute("PRAGMA user_version").fetchone()[0] == version:
                for statement in _statements(MIGRATIONS[version]):
                    conn.execute(statement)
                conn.execute(f"PRAGMA user_version = {version + 1}")
            conn.execute("COMMIT")
        except BaseException:
            conn.execute("ROLLBACK")
            raise
        version = conn.execute("PRAGMA user_version").fetchone()[0]
    return version


def _statements(script: str) -> list[str]:
    """Split a migration script into statements (no semicolons inside our literals)."""
    lines = [line.split("--", 1)[0] for line in script.splitlines()]
    return [s.strip() for s in "\n".join(lines).split(";") if s.strip()]
