"""Names and paths from the command line in bytes that are not UTF-8 (issue 11).

A command line is bytes; Python hands bytes that are not UTF-8 to the program as lone
surrogates (``os.fsdecode``), which SQLite cannot take. Every name a command looks up or stores
(``--name``, NAME arguments, ``--model``, ``--measurement``) must be refused in one line that
shows the bytes, exit 1, the store unchanged; paths (``--store``, ``-o``, the input file) are
bytes the file system takes as they are, so they must work, and be shown as ``\\xff``. Before the
fix every name case below ended in a ``UnicodeEncodeError`` traceback.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from brdfdb.cli.main import main
from brdfdb.store import Store
from tests.conftest import SHARED_DATA, store_state
from tests.reliability.budget import examples
from tests.stores import one_material_store

ASTM = SHARED_DATA / "cornell_astm" / "acryl_blue.astm"

#: Bytes that are not UTF-8 anywhere in a name: a lone continuation byte, a lead byte without
#: its continuation, an overlong form, a surrogate's UTF-8 form, 0xfe/0xff.
BAD = st.builds(lambda pre, bad, post: pre + bad + post,
                # not starting with "-": click would take it for an option (as any CLI would)
                st.binary(max_size=6).filter(lambda b: b.isascii() and not b.startswith(b"-")),
                st.sampled_from([b"\xff", b"\xfe", b"\x80", b"\xc3", b"\xe2\x82", b"\xc0\xaf",
                                 b"\xed\xa0\x80", b"\xf4\x90\x80\x80", b"\xff\xfe"]),
                st.binary(max_size=6)).filter(lambda b: not _is_utf8(b))  # b"\xc3" + b"\x80" is "À"


def _is_utf8(raw: bytes) -> bool:
    try:
        raw.decode("utf-8")
    except UnicodeDecodeError:
        return False
    return True


@pytest.fixture(scope="module")
def store_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return one_material_store(tmp_path_factory.mktemp("argv") / "s.sqlite", 200)


def commands(name: str, store: str, tmp: Path) -> list[list[str]]:
    """Every command that takes a name, with ``name`` in each such place."""
    out = str(tmp / "out")
    return [
        ["ingest", str(tmp / "m.astm"), "--store", store, "--name", name],
        ["show", name, "--store", store], ["fits", name, "--store", store],
        ["rm", name, "--store", store], ["fit", name, "--models", "lambert", "--store", store],
        ["convert", name, "--to", "csv", "-o", out + ".csv", "--store", store],
        ["export", name, "--to", "json", "-o", out + ".json", "--store", store],
        ["export", "mat", "--to", "json", "-o", out + ".json", "--model", name, "--store", store],
        ["report", name, "-o", out, "--store", store],
        ["eval", "empirical", "--measurement", name, "--theta-i", "0", "--theta-o", "0", "--phi-o", "0",
         "--store", store],
    ]


@settings(max_examples=examples(20), deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(raw=BAD)
def test_a_name_that_is_not_utf8_is_one_line(store_path, tmp_path_factory, capsys, raw: bytes) -> None:
    name = os.fsdecode(raw)
    tmp = tmp_path_factory.mktemp("cmd")
    shutil.copy(ASTM if ASTM.exists() else __file__, tmp / "m.astm")
    before = store_state(store_path)
    for args in commands(name, str(store_path), tmp):
        capsys.readouterr()
        assert main(args) == 1, args
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err, (args, err)
        assert "is not UTF-8 text" in err and "\\x" in err, (args, err)
        assert sorted(p.name for p in tmp.iterdir()) == ["m.astm"], args  # nothing written
    assert store_state(store_path) == before


@pytest.mark.skipif(not ASTM.exists(), reason="needs ../shared/data")
def test_paths_that_are_not_utf8_work(tmp_path, capsys) -> None:
    """A store, an input file and outputs named in such bytes: written where named, the bytes
    shown as ``\\xff`` on screen, a file name kept as shown; a name taken from it refused."""
    folder = tmp_path / os.fsdecode(b"d\xff")
    folder.mkdir()
    src = folder / os.fsdecode(b"m\xfe.astm")
    shutil.copy(ASTM, src)
    store = folder / os.fsdecode(b"s\xff.db")
    assert main(["ingest", str(src), "--store", str(store)]) == 1  # the name would be m\xfe
    err = capsys.readouterr().err
    assert "m\\xfe.astm: the file name is not UTF-8 text" in err and err.count("\n") == 1
    assert not store.exists()  # a refused ingest leaves no store behind
    assert main(["ingest", str(src), "--store", str(store), "--name", "m"]) == 0
    with Store(store, read_only=True) as s:
        assert s.summary("m").source_file == "m\\xfe.astm"
    assert main(["fit", "m", "--models", "lambert", "--store", str(store)]) == 0
    capsys.readouterr()
    for target, suffix in (("json", ".json"), ("mitsuba", ".xml"), ("gltf", ".gltf"), ("pbrt", ".pbrt")):
        out = folder / os.fsdecode(b"o\xff" + suffix.encode())
        assert main(["export", "m", "--to", target, "-o", str(out), "--store", str(store)]) == 0, target
        assert out.stat().st_size > 0
        assert "\\xff" in capsys.readouterr().out
    csv = folder / os.fsdecode(b"c\xff.csv")
    assert main(["convert", "m", "--to", "csv", "-o", str(csv), "--store", str(store)]) == 0
    site = folder / os.fsdecode(b"site\xff")
    assert main(["report", "m", "-o", str(site), "--store", str(store), "--jobs", "1"]) == 0
    assert (site / "index.html").is_file() and (site / "materials" / "m.html").is_file()
    assert "site\\xff" in capsys.readouterr().out


def test_a_missing_folder_is_shown_as_bytes(tmp_path, store_path, capsys) -> None:
    out = tmp_path / os.fsdecode(b"x\xff") / "o.json"
    assert main(["export", "mat", "--to", "json", "-o", str(out), "--store", str(store_path)]) == 1
    assert "x\\xff/o.json: folder" in capsys.readouterr().err  # was "x?/o.json"
