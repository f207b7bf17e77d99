"""The data commands end to end through the real entry point: ingest, ls, show, rm, convert."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from brdfdb.cli.main import main
from tests.conftest import store_state


def run(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err




@pytest.fixture
def astm_files(shared_data):
    return sorted((shared_data / "cornell_astm").glob("*.astm"))


def test_ingest_ls_show_rm(tmp_path, capsys, astm_files):
    store = str(tmp_path / "s.sqlite")
    code, out, err = run(capsys, "ingest", "--store", store, *map(str, astm_files))
    assert code == 0, err
    code, out, _ = run(capsys, "ls", "--store", store, "--json")
    rows = json.loads(out)
    assert [r["name"] for r in rows] == ["acryl_blue", "cayman", "garnet_red"]
    assert all(r["channel_kind"] == "spectral" and r["n_samples"] == 1439 for r in rows)
    code, out, _ = run(capsys, "show", "cayman", "--store", store, "--json")
    shown = json.loads(out)
    assert shown["metadata"]["SAMPLE_NAME"] == "Cayman Metallic"
    assert shown["measurement"]["format"] == "astm"
    assert run(capsys, "rm", "cayman", "--store", store)[0] == 0
    assert "cayman" not in run(capsys, "ls", "--store", store)[1]


def test_same_file_twice_is_reported(tmp_path, capsys, astm_files):
    store = str(tmp_path / "s.sqlite")
    run(capsys, "ingest", "--store", store, str(astm_files[0]))
    copy = tmp_path / "copy.astm"
    shutil.copy(astm_files[0], copy)
    code, out, _ = run(capsys, "ingest", "--store", store, str(copy))
    assert code == 0 and "already stored" in out
    assert len(json.loads(run(capsys, "ls", "--store", store, "--json")[1])) == 1


def test_name_clash_needs_replace(tmp_path, capsys, astm_files):
    store = str(tmp_path / "s.sqlite")
    run(capsys, "ingest", "--store", store, "--name", "x", str(astm_files[0]))
    before = store_state(store)
    code, _, err = run(capsys, "ingest", "--store", store, "--name", "x", str(astm_files[1]))
    assert code == 1 and err.startswith("brdfdb: ") and "--replace" in err and err.count("\n") == 1
    assert store_state(store) == before
    assert run(capsys, "ingest", "--store", store, "--name", "x", "--replace", str(astm_files[1]))[0] == 0


def test_store_from_environment(tmp_path, capsys, astm_files, monkeypatch):
    monkeypatch.setenv("BRDFDB_STORE", str(tmp_path / "env.sqlite"))
    assert run(capsys, "ingest", str(astm_files[0]))[0] == 0
    assert (tmp_path / "env.sqlite").exists()


@pytest.mark.parametrize("content, expect", [
    (b"", "empty"),
    (b"\x00\x01garbage that is no format at all", "unknown format"),
])
def test_bad_files_give_one_line_and_leave_store(tmp_path, capsys, astm_files, content, expect):
    store = str(tmp_path / "s.sqlite")
    run(capsys, "ingest", "--store", store, str(astm_files[0]))
    before = store_state(store)
    bad = tmp_path / "bad.dat"
    bad.write_bytes(content)
    code, _, err = run(capsys, "ingest", "--store", store, str(bad))
    assert code == 1 and expect in err and str(bad) in err and err.count("\n") == 1
    assert store_state(store) == before


def test_directory_given_as_file(tmp_path, capsys):
    code, _, err = run(capsys, "ingest", "--store", str(tmp_path / "s.sqlite"), str(tmp_path))
    assert code == 1 and "is a directory" in err


def test_help_shows_defaults(capsys):
    assert main(["ingest", "--help"]) == 0
    out = capsys.readouterr().out
    assert "--grid" in out and "--format" in out and "default: auto" in out


def test_convert_to_own_format_is_the_original_file(tmp_path, capsys):
    """A foreign MERL file (raw doubles the scale factors cannot reproduce) comes back byte for byte."""
    from brdfdb.grids import MERL_SIZE

    gen = np.random.default_rng(7)
    raw = np.exp(gen.uniform(-20, 10, (3, MERL_SIZE)))
    raw[gen.random(raw.shape) < 0.05] = -0.5
    original = np.array([90, 90, 180], "<i4").tobytes() + raw.astype("<f8").tobytes()
    src = tmp_path / "foreign.binary"
    src.write_bytes(original)
    store = str(tmp_path / "s.sqlite")
    assert run(capsys, "ingest", "--store", store, str(src))[0] == 0
    out = tmp_path / "back.binary"
    code, _, err = run(capsys, "convert", "foreign", "--to", "merl", "-o", str(out), "--store", store)
    assert code == 0, err
    assert out.read_bytes() == original


def test_convert_spectral_astm_to_merl(tmp_path, capsys, astm_files):
    store = str(tmp_path / "s.sqlite")
    run(capsys, "ingest", "--store", store, str(astm_files[1]))
    out = tmp_path / "cayman.binary"
    code, text, err = run(capsys, "convert", "cayman", "--to", "merl", "-o", str(out), "--store", store)
    assert code == 0, err
    assert "spectral converted" in text and "resampled" in text
    assert run(capsys, "ingest", "--store", store, "--name", "cayman_merl", str(out))[0] == 0
    csv = tmp_path / "cayman.csv"
    assert run(capsys, "convert", "cayman", "--to", "csv", "-o", str(csv), "--store", store)[0] == 0
    assert run(capsys, "ingest", "--store", store, "--name", "cayman_csv", str(csv))[0] == 0
    from brdfdb.store import Store

    with Store(store) as s:
        a, b = s.load("cayman"), s.load("cayman_csv")
    assert b.channels == a.channels and b.n_samples == a.n_samples
    np.testing.assert_allclose(b.angles, a.angles, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(b.values, a.values)
