"""The data commands end to end through the real entry point: ingest, ls, show, rm, convert."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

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


# --- masked counts samples, not (sample, channel) values ---------------------------------------


def _merl_file(tmp_path, valid_rgb=(True, True, True)) -> tuple[Path, int]:
    """A MERL file with data in every bin (some channels marked invalid when asked), and the number
    of its bins below the horizon, counted from the geometry (brdfdb.geometry.above_horizon)."""
    from brdfdb.geometry import above_horizon
    from brdfdb.grids import merl_directions
    from brdfdb.io import merl
    from brdfdb.measurement import Channels, Measurement, SourceInfo

    angles = merl._grid_angles()
    n = len(angles)
    valid = np.tile(np.array(valid_rgb), (n, 1))
    m = Measurement("gold", angles, np.full((n, 3), 0.25) * valid, valid, Channels.rgb(),
                    SourceInfo("gold.binary", "merl"), grid="merl")
    path = tmp_path / "gold.binary"
    path.write_bytes(merl.write(m))
    return path, int(np.count_nonzero(~above_horizon(*merl_directions())))


def test_masked_counts_samples_below_the_horizon_once(tmp_path, capsys):
    """A full MERL grid masks its below-horizon bins: that many samples, not 3 x that many values."""
    path, below = _merl_file(tmp_path)
    store = str(tmp_path / "s.sqlite")
    code, out, _ = run(capsys, "ingest", "--store", store, str(path))
    assert code == 0 and f"{below:,} masked" in out and f"{3 * below:,}" not in out
    (row,) = json.loads(run(capsys, "ls", "--json", "--store", store)[1])
    assert row["n_masked_samples"] == below and row["n_partly_masked"] == 0
    assert row["n_masked"] == 3 * below  # the SQL column keeps counting values (store compatibility)
    out = run(capsys, "ls", "--store", store)[1]
    assert f"{below:,}" in out and f"{3 * below:,}" not in out
    out = run(capsys, "show", "gold", "--store", store)[1]
    assert re.search(rf"n_masked_samples\W+{below}\b", out)
    assert re.search(rf"n_masked_values\W+{3 * below}\b", out)


def test_partly_masked_samples_are_counted_apart(tmp_path, capsys):
    """Blue invalid everywhere: above the horizon every sample is partly masked, none masked."""
    path, below = _merl_file(tmp_path, valid_rgb=(True, True, False))
    store = str(tmp_path / "s.sqlite")
    code, out, _ = run(capsys, "ingest", "--store", store, str(path))
    from brdfdb.grids import MERL_SIZE

    partly = MERL_SIZE - below
    assert code == 0 and f"{partly:,} partly masked" in out
    (row,) = json.loads(run(capsys, "ls", "--json", "--store", store)[1])
    assert (row["n_masked_samples"], row["n_partly_masked"]) == (below, partly)
    assert f"+{partly:,} partly" in run(capsys, "ls", "--store", store)[1]


def test_stores_written_before_the_sample_counts_still_list_them(tmp_path, capsys):
    """A schema-2 store (no sample-count columns) is migrated; its rows get their counts from the mask."""
    import sqlite3

    from brdfdb.store import Store
    from tests.conftest import make_measurement

    store = tmp_path / "old.sqlite"
    m = make_measurement(n=300)
    with Store(store) as s:
        s.ingest(m)
    conn = sqlite3.connect(store)
    conn.execute("ALTER TABLE measurements DROP COLUMN n_masked_samples")
    conn.execute("ALTER TABLE measurements DROP COLUMN n_partly_masked")
    conn.execute("PRAGMA user_version = 2")
    conn.commit()
    conn.close()
    rows_invalid = [int((~row).sum()) for row in m.valid]  # per sample, counted one by one
    expected = (sum(k == 3 for k in rows_invalid), sum(0 < k < 3 for k in rows_invalid))
    (row,) = json.loads(run(capsys, "ls", "--json", "--store", str(store))[1])
    assert (row["n_masked_samples"], row["n_partly_masked"]) == expected
    assert expected[1] > 0


def test_ls_and_show_json_give_lists(tmp_path, capsys, astm_files):
    """Channel names and wavelengths are JSON lists, not the text of a list."""
    from brdfdb.io import read_measurement

    store = str(tmp_path / "s.sqlite")
    run(capsys, "ingest", "--store", store, str(astm_files[1]))
    wl = list(read_measurement(astm_files[1]).channels.wavelengths_nm)
    (row,) = json.loads(run(capsys, "ls", "--json", "--store", store)[1])
    assert row["wavelengths_nm"] == wl and row["channel_names"] == [f"{w:g}nm" for w in wl]
    shown = json.loads(run(capsys, "show", "cayman", "--json", "--store", store)[1])["measurement"]
    assert shown["wavelengths_nm"] == wl and isinstance(shown["channel_names"], list)


def test_convert_says_how_much_of_the_merl_grid_has_data(tmp_path, capsys, astm_files):
    """1,439 scattered samples fill a sliver of the 1.1 million MERL bins: the note gives the share
    (counted again here from the written file) and stderr warns that the rest is masked."""
    from brdfdb.geometry import above_horizon
    from brdfdb.grids import merl_directions
    from brdfdb.io import merl

    store = str(tmp_path / "s.sqlite")
    run(capsys, "ingest", "--store", store, str(astm_files[1]))
    out = tmp_path / "cayman.binary"
    code, text, err = run(capsys, "convert", "cayman", "--to", "merl", "-o", str(out), "--store", store)
    assert code == 0
    back = merl.read(out.read_bytes(), str(out))
    above = above_horizon(*merl_directions())
    filled = int(np.count_nonzero(back.valid.any(axis=1) & above))
    assert f"data in {filled:,} of the {int(above.sum()):,} bins" in text and "masked" in text
    assert err.startswith("brdfdb: warning: cayman: the MERL file has data in only") and err.count("\n") == 1
    assert f"{100 * filled / above.sum():.2g}%" in err


def test_convert_of_a_full_merl_grid_does_not_warn(tmp_path):
    """Data in every bin above the horizon: 100% covered, no warning."""
    from brdfdb.convert import convert_measurement
    from brdfdb.io import merl

    path, _ = _merl_file(tmp_path)
    m = merl.read(path.read_bytes(), str(path))
    result = convert_measurement(m, "merl")
    assert result.warnings == [] and any("(100.0%)" in note for note in result.notes)


def test_ingest_and_ls_describe_channels_as_the_measurement_does(tmp_path, capsys, astm_files):
    """One description of a measurement's channels (Channels.describe) in every listing."""
    from brdfdb.io import read_measurement

    store = str(tmp_path / "s.sqlite")
    described = read_measurement(astm_files[1]).channels.describe()
    assert described.endswith(" nm") and " bands " in described
    assert described in run(capsys, "ingest", "--store", store, str(astm_files[1]))[1]
    assert described in run(capsys, "ls", "--store", store)[1]
