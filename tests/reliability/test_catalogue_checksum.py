"""The catalogue entry of a measurement (its row and its metadata rows) has a checksum (schema v5).

Arrays carry checksums since v4, but the text beside them (name, description, source file
details, channels, counts, the file's metadata) had none: a change made to it behind brdfdb's
back (a bit flip, another tool's UPDATE) was read as if brdfdb had stored it, and ``check-store``
said "ok". These tests change one field or one metadata row through SQL, outside brdfdb, and
require every load, ``show`` and ``check-store`` to name the damage in one line; unchanged
entries must never be called damaged. The reference is the row brdfdb wrote, read back whole.
"""

from __future__ import annotations

import sqlite3
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from brdfdb.cli.main import main
from brdfdb.store import Store, schema
from brdfdb.store.store import DamagedStoreError
from tests.conftest import make_measurement
from tests.reliability.budget import examples

#: Columns whose change a load can see (``id`` ties the arrays: changing it loses them instead).
FIELDS = [c for c in schema.ROW_COLUMNS if c != "id"]
FIT = {"model": "lambert1760:default", "metric": "l2", "params": {"kd": [0.5, 0.5, 0.5]}, "error": 0.1}


@pytest.fixture(scope="module")
def pristine(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("cat") / "s.sqlite"
    with Store(path) as s:
        s.ingest(make_measurement(200, name="m"))
        s.save_fit("m", dict(FIT), {"trace": np.zeros((2, 3))})
    return path


def _copy(src: Path, dst: Path) -> Path:
    dst.write_bytes(src.read_bytes())
    return dst


def _changed(value: object, how: int) -> object:
    """Another value of the same kind (text, integer, real, NULL)."""
    if value is None:
        return "x"
    if isinstance(value, str):
        return [value + "x", value[:-1] if value else "y", value.upper() if value != value.upper() else
                value.lower() + "z", "\u00e9" + value][how % 4]
    if isinstance(value, int):
        return value + (1, -1, 1000)[how % 3]
    new = [value * (1 + 2**-52), -value, value + 1.0][how % 3]
    return new if new != value else value + 1.0  # 0.0 times anything, and -0.0 == 0.0


@settings(max_examples=examples(60), deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(field=st.sampled_from([*FIELDS, "metadata key", "metadata value", "metadata gone", "metadata new"]),
       how=st.integers(0, 11))
def test_any_changed_field_is_named(pristine, tmp_path_factory, field: str, how: int) -> None:
    path = _copy(pristine, tmp_path_factory.mktemp("d") / "s.sqlite")
    conn = sqlite3.connect(path)
    if field.startswith("metadata"):
        if field == "metadata gone":
            conn.execute("DELETE FROM metadata WHERE ord = (SELECT MAX(ord) FROM metadata)")
        elif field == "metadata new":
            conn.execute("INSERT INTO metadata VALUES (1, 99, 'ADDED', 'behind brdfdb''s back')")
        else:
            col = field.split()[1]
            old = conn.execute(f"SELECT {col} FROM metadata WHERE ord = 0").fetchone()[0]
            conn.execute(f"UPDATE metadata SET {col} = ? WHERE ord = 0", (_changed(old, how),))
        name = "m"
    else:
        old = conn.execute(f"SELECT {field} FROM measurements").fetchone()[0]
        new = _changed(old, how)
        conn.execute(f"UPDATE measurements SET {field} = ?", (new,))
        name = new if field == "name" else "m"
    conn.commit()
    conn.close()
    with Store(path, read_only=True) as s:
        with pytest.raises(DamagedStoreError, match="catalogue entry"):
            s.load(name)
        problems = s.verify().problems
    assert len(problems) == 1 and "catalogue entry" in problems[0], problems


def test_an_unchanged_store_is_never_called_damaged(pristine, tmp_path, capsys) -> None:
    path = _copy(pristine, tmp_path / "s.sqlite")
    assert main(["check-store", "--store", str(path)]) == 0
    assert "ok: 1 measurements, 1 fits" in capsys.readouterr().out


def test_show_and_check_store_name_a_damaged_description(pristine, tmp_path, capsys) -> None:
    path = _copy(pristine, tmp_path / "s.sqlite")
    conn = sqlite3.connect(path)
    conn.execute("UPDATE measurements SET description = 'not what was stored'")
    conn.commit()
    conn.close()
    before = path.read_bytes()
    assert main(["show", "m", "--store", str(path)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "measurement 'm' is damaged: its catalogue entry" in err
    assert main(["check-store", "--store", str(path)]) == 1
    out = capsys.readouterr()
    assert "damaged: measurement 'm': its catalogue entry" in out.out and out.err.count("\n") == 1
    assert path.read_bytes() == before


def _v4_store(pristine: Path, path: Path) -> Path:
    """The same store as schema v4 wrote it: no row checksums, no batches table, no fit options
    hash, user_version 4."""
    _copy(pristine, path)
    conn = sqlite3.connect(path)
    conn.execute("ALTER TABLE fits DROP COLUMN options_hash")
    conn.execute("ALTER TABLE measurements DROP COLUMN row_sha256")
    for column in schema.FRAME_COLUMNS:  # added after v6
        conn.execute(f"ALTER TABLE measurements DROP COLUMN {column}")
    conn.execute("DROP TABLE batches")
    conn.execute("PRAGMA user_version = 4")
    conn.commit()
    conn.close()
    return path


def test_a_v4_store_is_read_without_writing_then_migrated(pristine, tmp_path) -> None:
    path = _v4_store(pristine, tmp_path / "v4.sqlite")
    before = path.read_bytes()
    with Store(path, read_only=True) as s:
        assert s.version == 4
        assert s.load("m").name == "m" and s.verify().problems == []
    assert path.read_bytes() == before  # a read-only open changed nothing
    with Store(path) as s:
        assert s.version == schema.SCHEMA_VERSION == 8
        assert s.verify().problems == []
    conn = sqlite3.connect(path)
    assert conn.execute("SELECT COUNT(*) FROM measurements WHERE row_sha256 IS NULL").fetchone()[0] == 0
    conn.execute("UPDATE metadata SET value = 'changed' WHERE ord = 0")
    conn.commit()
    conn.close()
    with Store(path, read_only=True) as s, pytest.raises(DamagedStoreError, match="catalogue entry"):
        s.load("m")


def test_a_missing_checksum_is_damage(pristine, tmp_path) -> None:
    path = _copy(pristine, tmp_path / "s.sqlite")
    conn = sqlite3.connect(path)
    conn.execute("UPDATE measurements SET row_sha256 = NULL")
    conn.commit()
    conn.close()
    with Store(path, read_only=True) as s, pytest.raises(DamagedStoreError, match="no checksum"):
        s.load("m")


def test_replace_and_every_write_keep_the_checksum_right(tmp_path) -> None:
    path = tmp_path / "s.sqlite"
    with Store(path) as s:
        s.ingest(make_measurement(100, name="a"))
        s.ingest(make_measurement(120, name="a", seed=5), replace=True)
        s.ingest(make_measurement(90, name="b", seed=6))
        s.save_fit("a", dict(FIT), {"trace": np.zeros((2, 3))})
        s.remove("b")
        assert s.verify().problems == [] and s.load("a").n_samples == 120
