"""Stored data that is silently wrong: damaged BLOBs, channel names, stores from before v4.

SQLite's ``PRAGMA integrity_check`` reads the b-tree structure, never the contents of a BLOB,
so bytes overwritten inside a stored array or source file pass it. The store checks a checksum
with every array and the sha256 of every source file as it reads them; these tests damage the
bytes inside the store file itself (not through SQL) and require every read to return exactly
what was stored or to fail with one StoreError line. The reference for "what was stored" is
the measurement as the test made it, compared with numpy's exact equality.
"""

from __future__ import annotations

import hashlib
import json
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from brdfdb.cli.main import main
from brdfdb.errors import StoreError
from brdfdb.measurement import Channels
from brdfdb.store import Store, arrays, schema
from tests.conftest import make_measurement
from tests.reliability.budget import examples

#: Records of the fit the store holds (the form ``save_fit`` takes).
FIT_RECORD = {"model": "lambert1760:default", "metric": "l2", "params": {"kd": [0.5, 0.5, 0.5]}, "error": 0.1}


def run(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def one_line_error(code: int, err: str, *words: str) -> str:
    lines = err.strip().splitlines()
    assert code == 1 and len(lines) == 1 and lines[0].startswith("brdfdb: "), (code, err)
    for word in words:
        assert word in lines[0], lines[0]
    return lines[0]


def _with_source(m, data: bytes):
    m.source.data, m.source.sha256 = data, hashlib.sha256(data).hexdigest()
    return m


def _pristine(folder: Path) -> tuple[Path, dict]:
    """A closed store (no -wal left) with raw and compressed arrays and sources, and a fit."""
    gen = np.random.default_rng(7)
    noisy = _with_source(make_measurement(n=400, name="noisy", seed=3), gen.bytes(30_000))  # stored raw
    text = b"".join(b"%d %d 0.%06d\n" % (i, i % 90, gen.integers(10**6)) for i in range(3000))
    wordy = _with_source(make_measurement(n=300, name="wordy", seed=4), text)  # stored zlib
    chain = gen.normal(size=(500, 4))
    path = folder / "pristine.sqlite"
    with Store(path) as s:
        s.ingest(noisy)
        s.ingest(wordy)
        fit_id = s.save_fit("noisy", dict(FIT_RECORD), {"chain": chain, "flat": np.zeros(2000)})
    expected = {"measurements": {m.name: m for m in (noisy, wordy)}, "fit": (fit_id, {"chain": chain,
                "flat": np.zeros(2000)})}
    return path, expected


class _Short(tuple):
    """The fixture's value, with a short repr in hypothesis's reports."""

    def __repr__(self) -> str:
        return "pristine store"


@pytest.fixture(scope="module")
def pristine(tmp_path_factory):
    return _Short(_pristine(tmp_path_factory.mktemp("integrity")))


def _blobs(path: Path) -> list[tuple[str, bytes]]:
    """(label, stored bytes) of every BLOB in the store, as SQLite holds them."""
    conn = sqlite3.connect(path)
    try:
        out = [(f"sources {sha[:8]}", data) for sha, data in conn.execute("SELECT sha256, data FROM sources")]
        out += [(f"sample_arrays {mid} {name}", data) for mid, name, data in
                conn.execute("SELECT measurement_id, name, data FROM sample_arrays")]
        out += [(f"fit_arrays {fid} {name}", data) for fid, name, data in
                conn.execute("SELECT fit_id, name, data FROM fit_arrays")]
        return out
    finally:
        conn.close()


def _file_offset(raw: bytes, blob: bytes, k: int) -> int | None:
    """Where byte ``k`` of ``blob`` lies in the file: a window around it found exactly once
    (a BLOB spans overflow pages, so a window must not cross a page boundary; a repetitive
    BLOB needs a wider one)."""
    for size in (24, 96, 384):
        window = min(size, len(blob))
        for lo in range(window):
            start = k - lo
            if start < 0 or start + window > len(blob):
                continue
            piece = blob[start:start + window]
            at = raw.find(piece)
            if at >= 0 and raw.find(piece, at + 1) < 0:
                return at + lo
    return None


def _read_everything(path: Path, expected: dict) -> list[str]:
    """Read every measurement, source file and fit array: each read returns exactly what was
    stored or raises a StoreError; returns the parts that raised."""
    failed = []
    with Store(path, read_only=True) as s:
        for name, m in expected["measurements"].items():
            try:
                back = s.load(name)
                for field in ("angles", "values", "valid"):
                    np.testing.assert_array_equal(getattr(back, field), getattr(m, field))
                assert back.channels == m.channels
            except StoreError:
                failed.append(f"measurement {name}")
            try:
                assert s.source_bytes(name) == m.source.data
            except StoreError:
                failed.append(f"source {name}")
        fit_id, fit_arrays = expected["fit"]
        try:
            back = s.fit_arrays(fit_id)
            assert back.keys() == fit_arrays.keys()
            for key, value in fit_arrays.items():
                np.testing.assert_array_equal(back[key], value)
        except StoreError:
            failed.append("fit")
    return failed


def _damage(src: Path, dst: Path, blob_index: int, where: float, length: int, pattern: bytes) -> bool:
    """Copy ``src`` to ``dst`` with ``length`` bytes of one BLOB overwritten in the file itself
    (from the relative position ``where``, within one page); False if nothing changed."""
    raw = bytearray(src.read_bytes())
    _, blob = _blobs(src)[blob_index % len(_blobs(src))]
    k = min(int(where * len(blob)), len(blob) - 1)
    at = _file_offset(bytes(raw), blob, k)
    assert at is not None, "a BLOB byte not found in the file"
    page = 4096
    end = min(at + length, (at // page + 1) * page, at + (len(blob) - k))
    new = (pattern * (end - at))[: end - at]
    changed = raw[at:end] != new
    raw[at:end] = new
    dst.write_bytes(bytes(raw))
    return changed


def test_sqlite_alone_does_not_see_damaged_blob_bytes(pristine, tmp_path, capsys):
    """The issue's case: 2,000 bytes overwritten inside a stored source file. integrity_check
    says ok; the store refuses the bytes, convert and check-store say so in one line."""
    src, expected = pristine
    path = tmp_path / "d.sqlite"
    index = [label for label, _ in _blobs(src)].index(
        f"sources {expected['measurements']['noisy'].source.sha256[:8]}")
    assert _damage(src, path, index, 0.4, 2000, bytes(range(256)))
    assert sqlite3.connect(path).execute("PRAGMA integrity_check").fetchone() == ("ok",)
    assert _read_everything(path, expected) == ["source noisy"]
    # its own format: convert would write the stored file "unchanged"
    code, out, err = run(capsys, "convert", "noisy", "--to", "csv", "-o", str(tmp_path / "o.csv"),
                         "--store", str(path))
    one_line_error(code, err, "the stored source file of measurement 'noisy' is damaged", "sha256")
    assert not (tmp_path / "o.csv").exists()
    code, out, err = run(capsys, "check-store", "--store", str(path))
    one_line_error(code, err, "1 damaged part")
    assert "the stored source file of measurement 'noisy'" in out and "sha256" in out


@settings(max_examples=examples(120), deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(blob=st.integers(0, 100), where=st.floats(0, 1), length=st.integers(1, 2000),
       pattern=st.binary(min_size=1, max_size=8))
def test_every_damaged_blob_byte_is_found_or_harmless(pristine, tmp_path, blob, where, length, pattern):
    src, expected = pristine
    path = tmp_path / f"d{blob}.sqlite"
    changed = _damage(src, path, blob, where, length, pattern)
    failed = _read_everything(path, expected)
    assert bool(failed) == changed, failed  # changed bytes are always found; unchanged never
    with Store(path, read_only=True) as s:
        assert bool(s.verify().problems) == changed


def test_a_damaged_zlib_blob_is_one_line_in_convert_and_report(tmp_path, capsys):
    """Also in a store from before checksums (v3), where only inflating can find the damage."""
    path = tmp_path / "s.sqlite"
    with Store(path) as s:
        s.ingest(make_measurement(n=300, name="m"))
    conn = sqlite3.connect(path)
    codec, blob = conn.execute("SELECT codec, data FROM sample_arrays WHERE name = 'valid'").fetchone()
    assert codec == arrays.ZLIB
    bad = blob[:10] + bytes(b ^ 0x55 for b in blob[10:40]) + blob[40:]
    conn.execute("UPDATE sample_arrays SET data = ? WHERE name = 'valid'", (bad,))
    conn.commit()
    for version in (4, 3):
        if version == 3:  # the v4 column gone: the reader must not rely on a checksum
            conn.execute("ALTER TABLE sample_arrays DROP COLUMN sha256")
            conn.execute("ALTER TABLE fit_arrays DROP COLUMN sha256")
            conn.execute("UPDATE measurements SET channel_names = 'R,G,B'")
            conn.execute("PRAGMA user_version = 3")
            conn.commit()
        for args in (["convert", "m", "--to", "csv", "-o", str(tmp_path / "o.csv")],
                     ["report", "m", "-o", str(tmp_path / f"site{version}")], ["check-store"]):
            code, _, err = run(capsys, *args, "--store", str(path))
            one_line_error(code, err, str(path))
            assert "Traceback" not in err
    conn.close()


@settings(max_examples=examples(60), deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(names=st.lists(st.text(min_size=1, max_size=6), min_size=1, max_size=4, unique=True))
def test_any_channel_names_round_trip(tmp_path, names):
    """Commas, quotes, brackets, spaces, any Unicode: the names come back as they went in."""
    path = tmp_path / "names.sqlite"
    path.unlink(missing_ok=True)
    with Store(path) as s:
        s.ingest(make_measurement(n=20, name="m", channels=Channels(names=tuple(names))))
    with Store(path, read_only=True) as s:
        assert s.load("m").channels.names == tuple(names)
        assert s.summaries()[0].channel_names == tuple(names)


def test_channel_named_a_comma_b_through_the_cli(tmp_path, capsys):
    path = tmp_path / "s.sqlite"
    with Store(path) as s:
        s.ingest(make_measurement(n=20, name="m", channels=Channels(names=("a,b", "c"))))
    code, out, err = run(capsys, "ls", "--json", "--store", str(path))
    assert code == 0, err
    assert json.loads(out)[0]["channel_names"] == ["a,b", "c"]
    code, out, err = run(capsys, "show", "m", "--json", "--store", str(path))
    assert code == 0, err
    assert json.loads(out)["measurement"]["channel_names"] == ["a,b", "c"]


def _v3_store(path: Path, names_text: str, n_channels: int) -> None:
    """A store as brdfdb wrote it at schema v3: no application id, no checksums, names joined
    by commas (the v3 code's own statements and column order)."""
    conn = sqlite3.connect(path)
    for step in schema.MIGRATIONS[:3]:
        for statement in schema._statements(step):
            conn.execute(statement)
    conn.execute("PRAGMA user_version = 3")
    m = make_measurement(n=50, name="old", channels=Channels(names=tuple(f"c{i}" for i in range(n_channels))))
    conn.execute(
        "INSERT INTO measurements (id, name, source_file, format, sha256, grid, ingested_at, n_samples,"
        " n_channels, n_masked, channel_kind, channel_names, value_semantics, angle_unit, angle_unit_stated)"
        " VALUES (1, 'old', 'old.csv', 'csv', ?, 'scattered', 'then', 50, ?, 0, 'named', ?, 'brdf',"
        " 'radians', 0)",
        (m.source.sha256, n_channels, names_text))
    for name in ("angles", "values", "valid"):
        dtype, shape, codec, blob, _ = arrays.encode(getattr(m, name))
        conn.execute("INSERT INTO sample_arrays VALUES (1, ?, ?, ?, ?, ?)", (name, dtype, shape, codec, blob))
    conn.execute("PRAGMA journal_mode = WAL")
    conn.commit()
    conn.close()


def test_a_v3_store_is_read_without_writing_then_stamped_and_migrated(tmp_path):
    """Before v4 a channel named 'a,b' made its measurement unloadable; now it loads, and the
    migration stores the names as JSON, adds checksums and stamps the application id."""
    path = tmp_path / "v3.sqlite"
    _v3_store(path, "a,b,c", 2)
    before = path.read_bytes()
    with Store(path, read_only=True) as s:
        assert s.version == 3
        assert s.load("old").channels.names == ("a", "b,c")
    assert path.read_bytes() == before  # a read-only open changed nothing
    with Store(path) as s:
        assert s.version == schema.SCHEMA_VERSION
        assert s.load("old").channels.names == ("a", "b,c")
        assert s.verify().problems == []
    conn = sqlite3.connect(path)
    assert conn.execute("PRAGMA application_id").fetchone()[0] == schema.APPLICATION_ID
    assert json.loads(conn.execute("SELECT channel_names FROM measurements").fetchone()[0]) == ["a", "b,c"]
    assert conn.execute("SELECT COUNT(*) FROM sample_arrays WHERE sha256 IS NULL").fetchone()[0] == 0


@pytest.mark.parametrize(("text", "n", "names"), [("R,G,B", 3, ["R", "G", "B"]), ("a,b", 1, ["a,b"]),
                                                 ("x,y,z,w", 3, ["x", "y", "z,w"])])
def test_old_channel_names(text, n, names):
    assert schema.old_channel_names("named", text, n, None) == names


def test_old_spectral_names_come_from_the_wavelengths():
    assert schema.old_channel_names("spectral", "400nm,5,5nm", 2, [400.0, 5.5]) == ["400nm", "5.5nm"]
