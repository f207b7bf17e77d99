"""A command that fails before it has anything to write leaves nothing new behind (issue 11).

``ingest`` of a refused file used to create the store file (and its ``-wal``/``-shm``) before
reading the file; ``report`` of a damaged measurement created the site folder, its assets and
an empty index. Each case below must leave the folder exactly as it was (its listing, and the
bytes of an existing store or index), and fail in one line.
"""

from __future__ import annotations

import os
import shutil
import sqlite3
from pathlib import Path

import pytest

from brdfdb.cli.main import main
from brdfdb.store import Store
from tests.conftest import SHARED_DATA, make_measurement
from tests.stores import add_material

ASTM = SHARED_DATA / "cornell_astm" / "acryl_blue.astm"


def _listing(folder: Path) -> dict[str, bytes | None]:
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() and not p.is_symlink() else None)
            for p in sorted(folder.rglob("*"))}


def _bad_inputs(folder: Path) -> dict[str, Path]:
    """Files every reader refuses, each for another reason."""
    bad = folder / "inputs"
    bad.mkdir()
    (bad / "notes.txt").write_text("not a measurement\n")
    (bad / "empty.astm").write_bytes(b"")
    (bad / "binary.csv").write_bytes(b"\x00\x01\x02" * 100)
    (bad / "a_folder.astm").mkdir()
    os.mkfifo(bad / "fifo.astm")
    shutil.copy(__file__, bad / os.fsdecode(b"name\xff.astm"))
    (bad / "infinite.csv").write_text("theta_i,phi_i,theta_o,phi_o,9" + "9" * 400 + "nm\n10,0,20,180,0.5\n")
    return {p.name: p for p in bad.iterdir()} | {"missing.astm": bad / "missing.astm"}


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    return _bad_inputs(tmp_path_factory.mktemp("bad"))


@pytest.mark.parametrize("case", ["notes.txt", "empty.astm", "binary.csv", "a_folder.astm", "fifo.astm",
                                  "name\udcff.astm", "infinite.csv", "missing.astm"])
def test_a_refused_ingest_leaves_no_new_store(inputs, tmp_path, capsys, case: str) -> None:
    store = tmp_path / "new.db"
    assert main(["ingest", str(inputs[case]), "--store", str(store)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("brdfdb: ") and "Traceback" not in err, err
    assert os.listdir(tmp_path) == [], os.listdir(tmp_path)  # no store, no -wal, no -shm


@pytest.mark.parametrize("case", ["notes.txt", "empty.astm", "a_folder.astm", "infinite.csv"])
def test_a_refused_ingest_leaves_an_existing_store_unchanged(inputs, tmp_path, capsys, case: str) -> None:
    store = tmp_path / "old.db"
    with Store(store) as s:
        s.ingest(make_measurement(100, name="kept"))
    before = store.read_bytes()
    listing = sorted(os.listdir(tmp_path))
    assert main(["ingest", str(inputs[case]), "--store", str(store)]) == 1
    assert store.read_bytes() == before and sorted(os.listdir(tmp_path)) == listing


@pytest.mark.skipif(not ASTM.exists(), reason="needs ../shared/data")
def test_a_refused_second_file_keeps_the_first(inputs, tmp_path, capsys) -> None:
    """Each file is its own transaction: the store made for the first file stays with it."""
    store = tmp_path / "new.db"
    assert main(["ingest", str(ASTM), str(inputs["notes.txt"]), "--store", str(store)]) == 1
    with Store(store, read_only=True) as s:
        assert s.names() == ["acryl_blue"]


def test_a_refused_name_through_store_checks_first(tmp_path, capsys) -> None:
    """An existing file that is not a store is named before any input is read (and not removed)."""
    other = tmp_path / "other.db"
    conn = sqlite3.connect(other)
    conn.execute("CREATE TABLE t (x)")
    conn.commit()
    conn.close()
    before = other.read_bytes()
    assert main(["ingest", str(tmp_path / "missing.astm"), "--store", str(other)]) == 1
    assert "not a brdfdb store" in capsys.readouterr().err
    assert other.read_bytes() == before




def _damaged_store(path: Path, names: list[str], damage: str) -> Path:
    with Store(path) as s:
        for i, name in enumerate(names):
            add_material(s, name, 200, seed=i + 1)
    conn = sqlite3.connect(path)
    if damage == "array":
        conn.execute("UPDATE sample_arrays SET sha256 = '00' || substr(sha256, 3) WHERE name = 'values'")
    else:
        conn.execute("UPDATE measurements SET description = 'changed behind brdfdb''s back'")
    conn.commit()
    conn.close()
    return path


@pytest.mark.parametrize("damage", ["array", "catalogue"])
@pytest.mark.parametrize("names", [["a"], ["a", "b"]])
def test_a_report_with_no_page_creates_nothing(tmp_path, capsys, damage: str, names: list[str]) -> None:
    store = _damaged_store(tmp_path / "s.db", names, damage)
    site = tmp_path / "out" / "site"
    (tmp_path / "out").mkdir()
    args = ["report", *names, "-o", str(site), "--store", str(store), "--jobs", "1"]
    assert main(args) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nothing was written" in err, err
    assert os.listdir(tmp_path / "out") == []  # the site folder this run made is gone


def test_a_report_with_no_page_keeps_an_earlier_site(tmp_path, capsys) -> None:
    good = tmp_path / "good.db"
    with Store(good) as s:
        add_material(s, "a", 200)
    site = tmp_path / "site"
    assert main(["report", "a", "-o", str(site), "--store", str(good), "--jobs", "1"]) == 0
    before = _listing(site)
    bad = _damaged_store(tmp_path / "bad.db", ["a"], "array")
    assert main(["report", "a", "-o", str(site), "--store", str(bad), "--jobs", "1"]) == 1
    assert _listing(site) == before  # the earlier index and page are not replaced by an empty one
