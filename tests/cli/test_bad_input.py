"""Every bad input of the foundation issue: one line naming the file and place, exit 1, store unchanged."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from brdfdb.cli.main import main
from tests.conftest import store_state

MERL_DIMS = struct.pack("<3i", 90, 90, 180)


def astm(header: str, rows: list[str]) -> bytes:
    return (header + "\n\n" + "\n".join(rows) + "\n").encode()


GOOD_ROWS = ["0.5,0,0.5,3.14159,0.2", "0.6,0,0.6,3.14159,0.3"]
HEADER = "SAMPLE_NAME t\nNUM_POINTS 2\nVARS theta_i,phi_i,theta_s,phi_s,550nm"


def bsdf(magic: bytes = b"tensor_file\0", dtype: int = 10, offset: int = 64, shape: int = 4) -> bytes:
    """A one-field tensor file (layout of the shared RGL files), with knobs to break it."""
    name = b"theta_i"
    field = struct.pack("<H", len(name)) + name + struct.pack("<HBQQ", 1, dtype, offset, shape)
    body = magic + bytes([1, 0]) + struct.pack("<I", 1) + field
    return body + b"\0" * max(0, 64 - len(body)) + np.zeros(4, "<f4").tobytes()


CASES = {
    "empty.astm": (b"", "empty"),
    "truncated.binary": (MERL_DIMS + b"\0" * 1000, "truncated"),
    "gigabytes.binary": (struct.pack("<3i", 90000, 90000, 180) + b"\0" * 64, "90000"),
    "mismatch.binary": (struct.pack("<3i", 90, 90, 90) + b"\0" * 8 * 3 * 90 * 90 * 90, "dimensions"),
    "num_points.astm": (astm(HEADER.replace("NUM_POINTS 2", "NUM_POINTS 3"), GOOD_ROWS), "NUM_POINTS"),
    "no_vars.astm": (astm("SAMPLE_NAME t\nNUM_POINTS 2", GOOD_ROWS), "VARS"),
    "text_field.astm": (astm(HEADER, [GOOD_ROWS[0], "0.6,0,abc,3.14159,0.3"]), "line"),
    "nan_angle.astm": (astm(HEADER, [GOOD_ROWS[0], "nan,0,0.6,3.14159,0.3"]), "line"),
    "out_of_range.astm": (astm("ANGLE_UNIT radians\n" + HEADER, [GOOD_ROWS[0], "0.6,0,2.5,3.14159,0.3"]),
                          "line"),
    "ambiguous_unit.astm": (astm(HEADER, [GOOD_ROWS[0], "0.6,0,2.5,3.14159,0.3"]), "degrees or radians"),
    "magic.bsdf": (bsdf(magic=b"tensor_fila\0"), "magic"),
    "dtype.bsdf": (bsdf(dtype=99), "dtype"),
    "offset.bsdf": (bsdf(offset=10**9), "byte"),
    "shape.bsdf": (bsdf(shape=10**12), "byte"),
    "unknown.dat": (b"\x89PNG\r\n\x1a\n not a measurement", "unknown format"),
}




@pytest.fixture(scope="module")
def store(tmp_path_factory):
    """A store with one good measurement in it."""
    path = tmp_path_factory.mktemp("store") / "s.sqlite"
    good = path.parent / "good.astm"
    good.write_bytes(astm(HEADER, GOOD_ROWS))
    assert main(["ingest", "--store", str(path), str(good)]) == 0
    return path


@pytest.mark.parametrize("file_name", sorted(CASES))
def test_bad_file(file_name, store, tmp_path, capsys):
    content, expect = CASES[file_name]
    bad = tmp_path / file_name
    bad.write_bytes(content)
    before = store_state(store)
    code = main(["ingest", "--store", str(store), str(bad)])
    err = capsys.readouterr().err
    assert code == 1
    assert err.startswith(f"brdfdb: {bad}") and err.count("\n") == 1, err
    assert expect.lower() in err.lower(), err
    assert "Traceback" not in err
    assert store_state(store) == before


def test_negative_and_nan_values_are_masked_and_counted(tmp_path, capsys):
    rows = ["0.5,0,0.5,3.14159,-0.2", "0.6,0,0.6,3.14159,nan", "0.7,0,0.7,3.14159,0.4"]
    path = tmp_path / "neg.astm"
    path.write_bytes(astm(HEADER.replace("NUM_POINTS 2", "NUM_POINTS 3"), rows))
    store = tmp_path / "s.sqlite"
    assert main(["ingest", "--store", str(store), str(path)]) == 0
    from brdfdb.store import Store

    with Store(store) as s:
        m = s.load("neg")
        assert s.summary("neg").n_masked == 2
    assert m.valid[:, 0].tolist() == [False, False, True]
    assert np.isfinite(m.values).all() and (m.values >= 0).all()
