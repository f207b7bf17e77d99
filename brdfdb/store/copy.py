"""A whole store copied into another, of either backend (``brdfdb store copy SRC DST``).

Every row is copied as it is, ids, times and checksums included, in one transaction on the
destination; before it commits, a digest of every measurement (catalogue row, metadata, arrays,
source file, batches) and of every fit (row and arrays) is computed on both sides and compared,
and the destination is read as the commands read it (:meth:`Store.verify`: every checksum).
Any difference rolls the copy back: the destination is left as it was.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from brdfdb.errors import StoreError
from brdfdb.store import schema
from brdfdb.store.store import Store

#: The tables in an order their rows can be inserted (parents first), each with its key.
TABLES = (
    ("sources", ("sha256",)),
    ("measurements", ("id",)),
    ("metadata", ("measurement_id", "ord")),
    ("sample_arrays", ("measurement_id", "name")),
    ("batches", ("measurement_id", "ord")),
    ("fits", ("id",)),
    ("fit_arrays", ("fit_id", "name")),
)
#: Tables whose rows can be large (arrays, source files): read and written one row at a time.
BULKY = frozenset({"sources", "sample_arrays", "fit_arrays"})
#: Digests shown when a copy does not verify.
MISMATCHES_SHOWN = 3


@dataclass(frozen=True)
class CopyOutcome:
    measurements: int
    fits: int
    arrays: int
    sources: int


def copy_store(src: Store, dst: Store, overwrite: bool = False) -> CopyOutcome:
    """Copy every row of ``src`` into ``dst`` (one transaction), verified before it commits.

    ``dst`` must hold no rows unless ``overwrite`` (then what it held goes in the same
    transaction). ``src`` must be at this brdfdb's schema version.
    """
    if src.version != schema.SCHEMA_VERSION:
        raise StoreError(f"{src.path}: a store at schema version {src.version}; copying needs version "
                         f"{schema.SCHEMA_VERSION}: run a command that writes to it (ingest, fit, rm) to "
                         "migrate it first")
    with dst.transaction() as out:
        held = _row_counts(out)
        if any(held.values()) and not overwrite:
            raise StoreError(f"{dst.path}: holds {held['measurements']:,} measurements and "
                             f"{held['fits']:,} fits already; a copy goes into an empty store (--overwrite "
                             "replaces what it holds)")
        for table, _ in reversed(TABLES):
            out.execute(f"DELETE FROM {table}")
        with src._snapshot():
            for table, key in TABLES:
                _copy_table(src._conn, out, table, key)
            want = digests(src._conn)
        if hasattr(dst, "reset_ids"):
            dst.reset_ids()
        _compare(want, digests(out), src, dst)
        check = dst.verify()
        if check.problems:
            raise StoreError(f"{dst.path}: the copy does not read back: {check.problems[0]}; nothing was "
                             "changed")
        counts = _row_counts(out)
    return CopyOutcome(counts["measurements"], counts["fits"], counts["sample_arrays"] + counts["fit_arrays"],
                       counts["sources"])


def _row_counts(conn: Any) -> dict[str, int]:
    return {table: int(conn.execute(f"SELECT COUNT(*) FROM {table}").fetchone()[0]) for table, _ in TABLES}


def _columns(table: str) -> list[str]:
    return sorted(schema.expected_columns(schema.SCHEMA_VERSION)[table])


def _copy_table(src: Any, out: Any, table: str, key: tuple[str, ...]) -> None:
    cols = _columns(table)
    insert = f"INSERT INTO {table} ({', '.join(cols)}) VALUES ({', '.join('?' * len(cols))})"
    select = f"SELECT {', '.join(cols)} FROM {table}"
    if table not in BULKY:
        rows = src.execute(f"{select} ORDER BY {', '.join(key)}").fetchall()
        out.executemany(insert, [tuple(r) for r in rows])
        return
    where = " AND ".join(f"{k} = ?" for k in key)
    for k in src.execute(f"SELECT {', '.join(key)} FROM {table} ORDER BY {', '.join(key)}").fetchall():
        out.execute(insert, tuple(src.execute(f"{select} WHERE {where}", tuple(k)).fetchone()))


def digests(conn: Any) -> dict[str, str]:
    """sha256 per measurement and per fit, keyed by its name (fits: by their natural key)."""
    out = {}
    names = {}
    for row in conn.execute("SELECT * FROM measurements ORDER BY id").fetchall():
        mid, names[row["id"]] = row["id"], row["name"]
        h = _hash_rows([_plain(row, "measurements")])
        h.update(_hash_rows(_rows(conn, "metadata", "measurement_id", mid)).digest())
        h.update(_hash_rows(_rows(conn, "batches", "measurement_id", mid)).digest())
        for arr in _array_rows(conn, "sample_arrays", "measurement_id", mid):
            h.update(arr)
        src = conn.execute("SELECT size, codec, data FROM sources WHERE sha256 = ?",
                           (row["sha256"],)).fetchone()
        if src is not None:
            h.update(f"source {src['size']} {src['codec']} ".encode() + hashlib.sha256(src["data"]).digest())
        out[f"measurement {row['name']!r}"] = h.hexdigest()
    for row in conn.execute("SELECT * FROM fits ORDER BY id").fetchall():
        h = _hash_rows([_plain(row, "fits")])
        for arr in _array_rows(conn, "fit_arrays", "fit_id", row["id"]):
            h.update(arr)
        key = f"fit {names.get(row['measurement_id'])!r} {row['model']} {row['metric']} [{row['bands']}]"
        out[key] = h.hexdigest()
    return out


def _plain(row: Any, table: str) -> list[Any]:
    return [[c, row[c]] for c in _columns(table)]


def _rows(conn: Any, table: str, owner: str, owner_id: int) -> list[list[Any]]:
    cols = _columns(table)
    rows = conn.execute(f"SELECT {', '.join(cols)} FROM {table} WHERE {owner} = ? ORDER BY {', '.join(cols)}",
                        (owner_id,)).fetchall()
    return [list(r) for r in rows]


def _array_rows(conn: Any, table: str, owner: str, owner_id: int) -> Iterator[bytes]:
    """Each array row: its description, its stored checksum and the sha256 of its bytes."""
    names = [r[0] for r in conn.execute(f"SELECT name FROM {table} WHERE {owner} = ? ORDER BY name",
                                        (owner_id,)).fetchall()]
    for name in names:
        r = conn.execute(f"SELECT dtype, shape, codec, data, sha256 FROM {table}"
                         f" WHERE {owner} = ? AND name = ?", (owner_id, name)).fetchone()
        yield (f"{name}\0{r['dtype']}\0{r['shape']}\0{r['codec']}\0{r['sha256']}\0".encode()
               + hashlib.sha256(r["data"]).digest())


def _hash_rows(rows: list[Any]) -> Any:
    text = json.dumps(rows, ensure_ascii=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode("ascii"))


def _compare(want: dict[str, str], got: dict[str, str], src: Store, dst: Store) -> None:
    bad = sorted(k for k in want.keys() | got.keys() if want.get(k) != got.get(k))
    if bad:
        shown = ", ".join(bad[:MISMATCHES_SHOWN]) + (", ..." if len(bad) > MISMATCHES_SHOWN else "")
        raise StoreError(f"{dst.path}: the copy of {src.path} does not match it ({len(bad):,} of "
                         f"{len(want):,} measurements and fits differ: {shown}); nothing was changed")
