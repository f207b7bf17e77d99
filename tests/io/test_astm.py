"""ASTM E1392 reader/writer: the three real Cornell files and hand-made good and bad files.

References: point count, bands, radians, SAMPLE_NAME, the ~646 sr^-1 cayman peak and the zero
values all come from shared/data/README.md; the mirror convention too (phi_i = 0, peaks near
phi_s = 180 deg).
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from brdfdb.errors import FormatError
from brdfdb.io import astm
from brdfdb.measurement import Channels
from tests.conftest import make_measurement

CORNELL = ("acryl_blue", "cayman", "garnet_red")


def _file(header: str, rows: list[str]) -> bytes:
    return (header + "\n\n" + "\n".join(rows) + "\n").encode()


SMALL_ROWS = [
    "0.5,0,0.5,3.14159,1.5,2.5,3.5",
    "0.2,0,0.7,1.0,0.0,0.1,0.2",
    "1.0,0,0.3,-1.0,-1,nan,0.3",
]
SMALL = _file("SAMPLE_NAME Test\nNUM_POINTS 3\nVARS theta_i,phi_i,theta_s,phi_s,R,G,B", SMALL_ROWS)


def _error(data: bytes, source: str = "bad.astm", **options: object) -> str:
    with pytest.raises(FormatError) as exc:
        astm.read(data, source, **options)
    msg = str(exc.value)
    assert msg.startswith(source), msg
    assert "\n" not in msg
    return msg


@pytest.mark.parametrize("stem", CORNELL)
def test_cornell_files_parse(shared_data, stem):
    path = shared_data / "cornell_astm" / f"{stem}.astm"
    m = astm.read(path.read_bytes(), str(path))
    assert m.name == stem
    assert m.n_samples == 1439
    assert m.channels.kind == "spectral"
    assert m.channels.wavelengths_nm == tuple(float(w) for w in range(400, 701, 10))
    assert m.source.angle_unit == "radians" and not m.source.angle_unit_stated
    assert m.metadata["NUM_POINTS"] == "1439"
    assert m.metadata["SAMPLE_NAME"] == m.description
    assert m.metadata["LAB_OPERATOR"] == "Eric P. F. Lafortune"
    assert m.metadata[astm.MASKED_COUNT_KEY] == "0"
    assert m.valid.all()
    assert np.count_nonzero(m.values == 0.0) > 0  # below the noise floor, valid
    # README: theta_i from 10 to 80 degrees, phi_i always 0
    assert np.degrees(m.angles[:, 0]).min() == pytest.approx(10, abs=1e-4)
    assert np.degrees(m.angles[:, 0]).max() == pytest.approx(80, abs=1e-4)
    assert np.all(m.angles[:, 1] == 0)


def test_cornell_cayman_peak_at_mirror(shared_data):
    path = shared_data / "cornell_astm" / "cayman.astm"
    m = astm.read(path.read_bytes(), str(path))
    assert m.description == "Cayman Metallic"
    assert m.values.max() == pytest.approx(646, abs=1.0)
    i = int(np.argmax(m.values.max(axis=1)))
    ti, _, to, po = m.angles[i]
    assert to == pytest.approx(ti, abs=math.radians(5))
    assert abs(math.cos(po) + 1) < 1e-3  # phi_s = +-180 deg: the mirror direction


def test_small_file_values_mask_and_metadata():
    m = astm.read(SMALL, "dir/small.astm")
    assert m.name == "small" and m.source.file_name == "small.astm"
    assert m.channels == Channels.rgb()
    np.testing.assert_array_equal(m.angles[0], [0.5, 0.0, 0.5, 3.14159])
    np.testing.assert_array_equal(m.values, [[1.5, 2.5, 3.5], [0.0, 0.1, 0.2], [0.0, 0.0, 0.3]])
    np.testing.assert_array_equal(m.valid, [[1, 1, 1], [1, 1, 1], [0, 0, 1]])
    assert m.metadata[astm.MASKED_COUNT_KEY] == "2"


def test_columns_in_another_order_give_the_same_measurement():
    order = [6, 2, 0, 4, 3, 1, 5]  # B, theta_s, theta_i, R, phi_s, phi_i, G
    names = ["theta_i", "phi_i", "theta_s", "phi_s", "R", "G", "B"]
    rows = [",".join(r.split(",")[k] for k in order) for r in SMALL_ROWS]
    data = _file(f"SAMPLE_NAME Test\nNUM_POINTS 3\nVARS {','.join(names[k] for k in order)}", rows)
    a, b = astm.read(SMALL, "a.astm"), astm.read(data, "a.astm")
    np.testing.assert_array_equal(a.angles, b.angles)
    np.testing.assert_array_equal(a.values, b.values)
    np.testing.assert_array_equal(a.valid, b.valid)
    assert a.channels == b.channels


def test_spectral_columns_sorted_and_alias_names():
    data = _file("NUM_POINTS 1\nVARS theta_r,phi_r,theta_i,phi_i,700,400.5 nm,550nm",
                 ["0.1,0.2,0.3,0,7,4,5.5"])
    m = astm.read(data, "s.astm")
    assert m.channels.wavelengths_nm == (400.5, 550.0, 700.0)
    np.testing.assert_array_equal(m.values, [[4, 5.5, 7]])
    np.testing.assert_array_equal(m.angles, [[0.3, 0, 0.1, 0.2]])


def test_named_and_colour_word_channels():
    rgb = astm.read(_file("VARS theta_i,phi_i,theta_o,phi_o,blue,Red,green", ["0,0,0,0,3,1,2"]), "c.astm")
    assert rgb.channels == Channels.rgb()
    np.testing.assert_array_equal(rgb.values, [[1, 2, 3]])
    named = astm.read(_file("VARS theta_i,phi_i,theta_o,phi_o,Y,UV", ["0,0,0,0,1,2"]), "n.astm")
    assert named.channels == Channels(names=("Y", "UV")) and named.channels.kind == "named"


def test_degrees_decided_from_values():
    m = astm.read(_file("VARS theta_i,phi_i,theta_s,phi_s,R", ["45,0,60,180,1", "10,0,90,-90,1"]), "d.astm")
    assert m.source.angle_unit == "degrees" and not m.source.angle_unit_stated
    np.testing.assert_allclose(m.angles, np.radians([[45, 0, 60, 180], [10, 0, 90, -90]]), rtol=1e-15)


@pytest.mark.parametrize("header", ["ANGLE_UNIT degrees", "UNITS deg", "ANGLES in degrees"])
def test_stated_unit_in_header(header):
    # theta <= 1.5: from the values alone this would be radians
    m = astm.read(_file(f"{header}\nVARS theta_i,phi_i,theta_s,phi_s,R", ["1.5,0,1.0,1.2,1"]), "u.astm")
    assert m.source.angle_unit == "degrees" and m.source.angle_unit_stated
    np.testing.assert_allclose(m.angles[0], np.radians([1.5, 0, 1.0, 1.2]))


def test_stated_unit_in_vars_names_and_option():
    m = astm.read(_file("VARS theta_i_deg,phi_i_deg,theta_s(deg),phi_s [deg],R", ["1,0,1,1,1"]), "v.astm")
    assert m.source.angle_unit == "degrees" and m.source.angle_unit_stated
    m = astm.read(_file("VARS theta_i,phi_i,theta_s,phi_s,R", ["1,0,1,1,1"]), "v.astm", angle_unit="degrees")
    assert m.source.angle_unit == "degrees" and m.source.angle_unit_stated
    np.testing.assert_allclose(m.angles[0, 0], math.radians(1))


def test_units_key_about_values_is_ignored():
    m = astm.read(_file("UNITS 1/sr\nVARS theta_i,phi_i,theta_s,phi_s,R", ["1.0,0,1,1,1"]), "v.astm")
    assert m.source.angle_unit == "radians" and not m.source.angle_unit_stated


def test_repeated_keys_and_blank_lines_kept():
    data = b"COMMENT first\n\nCOMMENT second\nVARS theta_i,phi_i,theta_s,phi_s,R\n\n0,0,0,0,1\n\n"
    m = astm.read(data, "r.astm")
    assert m.metadata["COMMENT"] == "first\nsecond"
    assert m.n_samples == 1


def test_write_read_round_trip_exact(rng):
    m = make_measurement(200, Channels.spectral([400, 550, 700]))
    m.metadata["MULTI"] = "one\ntwo"
    m2 = astm.read(astm.write(m), "rt.astm")
    np.testing.assert_array_equal(m2.angles, m.angles)
    np.testing.assert_array_equal(m2.values, m.values)
    np.testing.assert_array_equal(m2.valid, m.valid)
    assert m2.channels == m.channels
    assert m2.metadata["MULTI"] == "one\ntwo" and m2.metadata["SAMPLE_NAME"] == m.name


def test_write_drops_stale_unit_key():
    data = _file("ANGLE_UNIT degrees\nVARS theta_i,phi_i,theta_s,phi_s,R", ["45,0,30,180,1"])
    m = astm.read(data, "w.astm")
    m2 = astm.read(astm.write(m), "w2.astm")  # written in radians: the old key must not survive
    np.testing.assert_array_equal(m2.angles, m.angles)


def test_sniff():
    assert astm.sniff(SMALL[:100])
    assert not astm.sniff(b"theta_i,phi_i,theta_o,phi_o,R\n0,0,0,0,1\n")
    assert not astm.sniff(b"\x5a\x00\x00\x00\x5a\x00\x00\x00\xb4\x00\x00\x00")


VARS = "VARS theta_i,phi_i,theta_s,phi_s,R,G"


@pytest.mark.parametrize("data, where, what", [
    (_file("NUM_POINTS 3\n" + VARS, ["0,0,0,0,1,1", "0,0,0,0,1,1"]), "line 1", "NUM_POINTS says 3"),
    (_file("NUM_POINTS many\n" + VARS, ["0,0,0,0,1,1"]), "line 1", "whole number"),
    (_file("SAMPLE_NAME x", ["0,0,0,0,1,1"]), "line 3", "before any VARS"),
    (b"SAMPLE_NAME x\n", None, "no VARS line"),
    (_file(VARS, ["0,0,0,0,1,1", "0,0,0,0,1,abc"]), "line 4, column 6 (G)", "expected a number"),
    (_file(VARS, ["0,0,0,0,1,1", "0,0,0,0,1,1_0"]), "line 4, column 6 (G)", "expected a number"),
    (_file(VARS, ["0,0,0,0,1,1", "0,0,0,0,1"]), "line 4", "expected 6 fields, found 5"),
    (_file(VARS, ["0,0,nan,0,1,1"]), "line 3, column 3 (theta_s)", "angle nan is not a finite number"),
    (_file(VARS, ["0,0,1.2,0,1,1", "1.7,0,0,0,1,1"]), None, "degrees or radians"),
    (_file(VARS, ["0,0,10,0,1,1", "95,0,0,0,1,1"]), "line 4, column 1 (theta_i)", "95 degrees is not in"),
    (_file(VARS, ["-0.1,0,0,0,1,1"]), "line 3, column 1 (theta_i)", "-0.1 radians is not in [0, 90]"),
    (_file(VARS, ["10,0,10,400,1,1"]), "line 3, column 4 (phi_s)", "[-360, 360]"),
    (_file("VARS theta_i,theta_s,phi_s,R", ["0,0,0,1"]), "line 1 (VARS)", "no phi_i column"),
    (_file("VARS theta_i,phi_i,theta_s,phi_s", ["0,0,0,0"]), "line 1 (VARS)", "no channel columns"),
    (_file("VARS theta_i,phi_i,theta_s,phi_s,theta_r,R", ["0,0,0,0,0,1"]), "line 1 (VARS)", "two columns"),
    (_file("VARS theta_i,phi_i,theta_s,phi_s,R,R", ["0,0,0,0,1,1"]), "line 1 (VARS)", "repeated"),
    (_file("ANGLE_UNIT deg\nVARS theta_i_rad,phi_i,theta_s,phi_s,R", ["0,0,0,0,1"]), "line 2",
     "VARS names say radians"),
    (_file(VARS, []), None, "no data rows"),
    (b"VARS theta_i\x00", "byte 12", "binary data"),
])
def test_bad_files(data, where, what):
    msg = _error(data)
    if where is not None:
        assert msg.startswith(f"bad.astm: {where}:"), msg
    assert what in msg, msg


def test_line_numbers_count_blank_lines():
    data = b"\n\nVARS theta_i,phi_i,theta_s,phi_s,R\n\n\n0,0,0,0,1\n\n0,0,x,0,1\n"
    assert re.match(r"bad\.astm: line 8, column 3 \(theta_s\):", _error(data))


def test_unknown_option_refused():
    with pytest.raises(Exception, match="unknown reader option"):
        astm.read(SMALL, "a.astm", angle_units="degrees")
