"""Every table is readable at 80 and 100 columns: no cell is cut, every name and number appears whole.

rich squeezes a table wider than the terminal by cutting its widest columns ("1,458," for
1,458,000, a name one letter wide). The reference for "whole" is the data itself: each name and
each number the JSON output gives must appear, unbroken, in the printed table, and no line may be
wider than the terminal. The widths are set on the CLI's own console (as a terminal of that size
sets them); one test runs ``brdfdb ls`` in a real pseudo-terminal of 80 columns.
"""

from __future__ import annotations

import fcntl
import json
import os
import pty
import re
import struct
import subprocess
import sys
import termios
from pathlib import Path

import numpy as np
import pytest
from rich.table import Table

from brdfdb.cli import common
from brdfdb.cli.main import main
from tests import procs
from tests.conftest import REPO

WIDTHS = (80, 100)

#: A long name without spaces (names are never broken across lines).
LONG_NAME = "vch_golden_yellow_rgb_measured_2026_batch_b"


def run(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def store(tmp_path_factory, shared_data_dir) -> Path:
    """Cornell ASTM files, an RGL file, and a MERL file on the full grid (1,458,000 samples)."""
    from brdfdb.io import merl
    from brdfdb.measurement import Channels, Measurement, SourceInfo

    tmp = tmp_path_factory.mktemp("layout")
    path = tmp / "s.sqlite"
    angles = merl._grid_angles()
    n = len(angles)
    values = np.full((n, 3), 0.2) * np.array([1.0, 0.7, 0.4])
    m = Measurement("gold", angles, values, np.ones((n, 3), bool), Channels.rgb(),
                    SourceInfo("gold.binary", "merl"), grid="merl")
    (tmp / "gold.binary").write_bytes(merl.write(m))
    files = [*sorted((shared_data_dir / "cornell_astm").glob("*.astm")),
             shared_data_dir / "rgl_epfl" / "paper_white_rgb.bsdf", tmp / "gold.binary"]
    assert main(["ingest", "--store", str(path), *map(str, files)]) == 0
    rgl = shared_data_dir / "rgl_epfl" / "vch_golden_yellow_rgb.bsdf"
    assert main(["ingest", "--store", str(path), "--name", LONG_NAME, str(rgl)]) == 0
    models = "lambert,cook-torrance,cook_torrance1982:walter_beckmann_schlick"
    assert main(["fit", "cayman", "--models", models, "--no-uncertainty", "--store", str(path)]) == 0
    return path


@pytest.fixture(scope="module")
def shared_data_dir() -> Path:
    from tests.conftest import SHARED_DATA

    if not SHARED_DATA.is_dir():
        pytest.skip(f"{SHARED_DATA} is not present")
    return SHARED_DATA


@pytest.fixture(params=WIDTHS)
def width(request, monkeypatch) -> int:
    monkeypatch.setattr(common.console, "width", request.param)
    return request.param


def _lines_fit(out: str, width: int) -> None:
    too_wide = [line for line in out.splitlines() if len(line) > width]
    assert not too_wide, f"lines wider than {width}: {too_wide[:3]}"


def _whole(out: str, words: list[str]) -> None:
    """Each word appears with no letter of it on another line (a cut cell fails this), and not as
    part of a longer word or number ("1,458," is not 1,458,000)."""
    missing = [w for w in words if not re.search(rf"(?<![\w.])(?<!\d,){re.escape(w)}(?![\w.]|,\d)", out)]
    assert not missing, f"not shown whole: {missing}"


def test_ls_every_name_and_number_whole(store, width, capsys) -> None:
    rows = json.loads(run(capsys, "ls", "--json", "--store", str(store))[1])
    code, out, _ = run(capsys, "ls", "--store", str(store))
    assert code == 0
    _lines_fit(out, width)
    words = [w for r in rows for w in (r["name"], f"{r['n_samples']:,}")]
    _whole(out, words)
    assert "1,458,000" in words and LONG_NAME in words


def test_fits_every_model_and_parameter_whole(store, width, capsys) -> None:
    from brdfdb.cli.fit_cmds import _num

    records = json.loads(run(capsys, "fits", "cayman", "--json", "--store", str(store))[1])
    code, out, _ = run(capsys, "fits", "cayman", "--store", str(store))
    assert code == 0
    _lines_fit(out, width)
    words = [r["model"] for r in records]
    for r in records:
        for value in r["params"].values():
            words += [_num(v) for v in (value if isinstance(value, list) else [value])]
        words.append(_num(r["error"]))
    assert "cook_torrance1982:walter_beckmann_schlick" in words
    _whole(out, words)


def test_fit_table_every_model_and_error_whole(store, width, capsys) -> None:
    from brdfdb.cli.fit_cmds import _num

    code, out, _ = run(capsys, "fit", "cayman", "--models", "lambert,cook-torrance", "--no-uncertainty",
                       "--refit", "--store", str(store))
    assert code == 0
    _lines_fit(out, width)
    records = json.loads(run(capsys, "fits", "cayman", "--json", "--store", str(store))[1])
    chosen = ("lambert1760:default", "cook_torrance1982:beckmann_schlick")
    fitted = [r for r in records if r["model"] in chosen]
    _whole(out, ["cayman", *(r["model"] for r in fitted),
                 *(_num(v) for r in fitted for v in r["errors"].values())])


def test_show_and_models_fit(store, width, capsys) -> None:
    code, out, _ = run(capsys, "show", LONG_NAME, "--store", str(store))
    assert code == 0
    _lines_fit(out, width)
    shown = json.loads(run(capsys, "show", LONG_NAME, "--json", "--store", str(store))[1])
    _whole(out, [LONG_NAME, shown["measurement"]["sha256"], f"{shown['measurement']['n_samples']}"])
    code, out, _ = run(capsys, "models")
    assert code == 0
    _lines_fit(out, width)
    _whole(out, ["cook_torrance1982:walter_beckmann_schlick", "kappa", "[0, 1]"])


def test_a_word_longer_than_any_column_switches_to_the_list_layout() -> None:
    """Columns that cannot all keep their longest word: each row becomes a heading and fields."""
    from rich.console import Console

    table = Table(title="t")
    for col in ("name", "value", "note"):
        table.add_column(col)
    table.add_row("x" * 50, "1,234,567,890", "a " * 20)
    out = Console(width=60, record=True, file=open(os.devnull, "w"))  # noqa: SIM115
    out.print(common.layout_table(table, 60))
    text = out.export_text()
    _whole(text, ["x" * 50, "1,234,567,890"])
    assert "value: 1,234,567,890" in text
    _lines_fit(text, 60)


# ---------------------------------------------------------------------------------------------
# A real terminal: the width comes from the pty's window size, as in a user's terminal


def _run_in_terminal(args: list[str], columns: int) -> tuple[int, str]:
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 50, columns, 0, 0))
    env = dict(os.environ, PYTHONPATH=str(REPO), TERM="xterm-256color", NO_COLOR="1")
    for key in ("COLUMNS", "LINES", "BRDFDB_STORE"):
        env.pop(key, None)
    proc = subprocess.Popen([sys.executable, "-m", "brdfdb.cli.main", *args], stdin=slave, stdout=slave,
                            stderr=slave, env=env, start_new_session=True)
    os.close(slave)
    status, text = procs.read_terminal(master, proc, 120)
    text = text.replace("\r\n", "\n")
    return status, re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", text)


@pytest.mark.parametrize("columns", WIDTHS)
def test_ls_in_a_terminal_of_80_and_100_columns(store, columns) -> None:
    status, out = _run_in_terminal(["ls", "--store", str(store)], columns)
    assert status == 0, out
    _lines_fit(out, columns)
    _whole(out, ["acryl_blue", "cayman", "garnet_red", "paper_white_rgb", "gold", LONG_NAME,
                 "1,458,000", "129,600", "1,439"])
