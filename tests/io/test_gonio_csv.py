"""Goniometer CSV/TSV reader/writer on hand-made files.

References: the expected angles are the rows' own numbers converted with math.radians; the
BRDF*cos check uses a Lambertian surface, f = rho / pi (Lambert 1760), so f*cos(theta_o)
divided back must give rho / pi at every angle.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from brdfdb.errors import FormatError
from brdfdb.io import detect_format, gonio_csv
from brdfdb.measurement import BRDF, BRDF_COS_CONVERTED, Channels
from tests.conftest import make_measurement

ROWS_DEG = [(30, 0, 30, 180, 0.5, 0.4, 0.3), (60, 0, 10, -90, 0.2, 0.1, 0.0), (0, 0, 90, 45, -1, 0.1, 0.2)]


def _csv(header: str, rows=ROWS_DEG, delim: str = ",", comments: str = "") -> bytes:
    body = "\n".join(delim.join(str(v) for v in r) for r in rows)
    return (comments + header.replace(",", delim) + "\n" + body + "\n").encode()


def _expected_angles(rows=ROWS_DEG) -> np.ndarray:
    return np.radians(np.array([r[:4] for r in rows], dtype=float))


@pytest.mark.parametrize("header, comments", [
    ("theta_i_deg,phi_i_deg,theta_o_deg,phi_o_deg,R,G,B", ""),
    ("theta_i [deg],phi_i [deg],theta_r [deg],phi_r [deg],R,G,B", ""),
    ("Theta_i (degrees),phi_i (degrees),theta_s(deg),phi_s(deg),red,green,blue", ""),
    ("theta_i,phi_i,theta_o,phi_o,R,G,B", "# units: degrees\n"),
    ("theta_i deg,phi_i,theta_o,phi_o,R,G,B", "# angle_unit: deg\n"),
])
def test_degree_spellings(header, comments):
    m = gonio_csv.read(_csv(header, comments=comments), "lab/run1.csv")
    assert m.name == "run1" and m.source.format == "csv"
    assert m.source.angle_unit == "degrees" and m.source.angle_unit_stated
    assert m.channels == Channels.rgb()
    np.testing.assert_array_equal(m.angles, _expected_angles())
    np.testing.assert_array_equal(m.values, [[0.5, 0.4, 0.3], [0.2, 0.1, 0.0], [0.0, 0.1, 0.2]])
    np.testing.assert_array_equal(m.valid, [[1, 1, 1], [1, 1, 1], [0, 1, 1]])
    assert m.metadata["brdfdb.masked_count"] == "1"


def test_radians_stated_and_decided():
    rows = [(*np.radians(r[:4]).tolist(), *r[4:]) for r in ROWS_DEG]
    stated = gonio_csv.read(_csv("theta_i (rad),phi_i (rad),theta_o (rad),phi_o (rad),R,G,B", rows), "r.csv")
    decided = gonio_csv.read(_csv("theta_i,phi_i,theta_o,phi_o,R,G,B", rows), "r.csv")
    assert stated.source.angle_unit == "radians" and stated.source.angle_unit_stated
    assert decided.source.angle_unit == "radians" and not decided.source.angle_unit_stated
    for m in (stated, decided):
        np.testing.assert_array_equal(m.angles, np.array([r[:4] for r in rows]))


def test_degrees_decided_from_values():
    m = gonio_csv.read(_csv("theta_i,phi_i,theta_o,phi_o,R,G,B"), "d.csv")
    assert m.source.angle_unit == "degrees" and not m.source.angle_unit_stated
    np.testing.assert_array_equal(m.angles, _expected_angles())


@pytest.mark.parametrize("delim", [",", "\t", ";"])
def test_delimiters_give_the_same_measurement(delim):
    ref = gonio_csv.read(_csv("theta_i_deg,phi_i_deg,theta_o_deg,phi_o_deg,550nm,450,650 nm"), "a.csv")
    m = gonio_csv.read(_csv("theta_i_deg,phi_i_deg,theta_o_deg,phi_o_deg,550nm,450,650 nm", delim=delim),
                       "a.tsv")
    assert m.channels.wavelengths_nm == (450.0, 550.0, 650.0)
    np.testing.assert_array_equal(m.values, ref.values)
    np.testing.assert_array_equal(m.values[0], [0.4, 0.5, 0.3])  # sorted by wavelength
    np.testing.assert_array_equal(m.angles, ref.angles)


def test_delimiter_option():
    data = _csv("theta_i_deg|phi_i_deg|theta_o_deg|phi_o_deg|R|G|B".replace("|", ":"), delim=":")
    m = gonio_csv.read(data, "colon.txt", delimiter=":")
    np.testing.assert_array_equal(m.angles, _expected_angles())


def test_brdf_cos_converted_analytically():
    """Lambert rho = 0.6: the file holds rho/pi * cos(theta_o); the reader must return rho/pi."""
    rho = 0.6
    theta_o = [0.0, 20.0, 45.0, 70.0, 89.0, 90.0]
    rows = [(30, 0, t, 180, rho / math.pi * math.cos(math.radians(t))) for t in theta_o]
    data = _csv("theta_i_deg,phi_i_deg,theta_o_deg,phi_o_deg,Y", rows, comments="# values: BRDF*cos\n")
    m = gonio_csv.read(data, "cos.csv")
    assert m.source.value_semantics == BRDF_COS_CONVERTED
    np.testing.assert_allclose(m.values[:-1, 0], rho / math.pi, rtol=1e-12)
    assert not m.valid[-1, 0]  # cos(90 deg) = 0: nothing to divide by
    assert m.valid[:-1].all()
    plain = gonio_csv.read(data.replace(b"BRDF*cos", b"brdf"), "cos.csv")
    assert plain.source.value_semantics == BRDF
    np.testing.assert_array_equal(plain.values[:, 0], [r[4] for r in rows])


@pytest.mark.parametrize("spelling", ["brdf_cos", "BRDF·cos", "brdf cos(theta_o)"])
def test_brdf_cos_spellings(spelling):
    data = _csv("theta_i_deg,phi_i_deg,theta_o_deg,phi_o_deg,R,G,B", comments=f"# values: {spelling}\n")
    m = gonio_csv.read(data, "c.csv")
    assert m.source.value_semantics == BRDF_COS_CONVERTED
    np.testing.assert_allclose(m.values[0], np.array([0.5, 0.4, 0.3]) / math.cos(math.radians(30)))


def test_comment_metadata_and_description():
    comments = ("# Sample_Name: red paint\n# operator: A. N. Other\n# note: one\n# just a remark\n"
                "# note: two\n")
    m = gonio_csv.read(_csv("theta_i_deg,phi_i_deg,theta_o_deg,phi_o_deg,R,G,B", comments=comments), "m.csv")
    assert m.metadata["Sample_Name"] == "red paint" and m.description == "red paint"
    assert m.metadata["operator"] == "A. N. Other"
    assert m.metadata["note"] == "one\ntwo"


def test_round_trip_degrees_and_radians():
    m = make_measurement(300)
    m.metadata["multi"] = "a\nb"
    rad = gonio_csv.read(gonio_csv.write(m, degrees=False), "rt.csv")
    np.testing.assert_array_equal(rad.angles, m.angles)  # repr is exact
    deg = gonio_csv.read(gonio_csv.write(m), "rt.csv")
    np.testing.assert_allclose(deg.angles, m.angles, rtol=4e-16, atol=1e-300)  # radians(degrees(x))
    for back in (rad, deg):
        np.testing.assert_array_equal(back.values, m.values)
        np.testing.assert_array_equal(back.valid, m.valid)
        assert back.channels == m.channels
        assert back.metadata["multi"] == "a\nb" and back.metadata["SAMPLE_NAME"] == m.name
        assert back.source.angle_unit_stated


def test_round_trip_spectral_and_named():
    for ch in (Channels.spectral([400, 555.5, 700]), Channels(names=("Y", "UV"))):
        m = make_measurement(20, ch)
        back = gonio_csv.read(gonio_csv.write(m), "rt.csv")
        assert back.channels == ch
        np.testing.assert_array_equal(back.values, m.values)


def test_sniff_and_detection():
    data = _csv("theta_i_deg,phi_i_deg,theta_o_deg,phi_o_deg,R,G,B", comments="# units: degrees\n")
    assert gonio_csv.sniff(data)
    assert gonio_csv.sniff(_csv("theta_i,phi_i,theta_r,phi_r,550", delim="\t"))
    assert not gonio_csv.sniff(b"VARS theta_i,phi_i,theta_s,phi_s,R\n")
    assert not gonio_csv.sniff(b"x,y,z\n1,2,3\n")
    assert detect_format(data, "run.txt") == "csv"


HEADER = "theta_i_deg,phi_i_deg,theta_o_deg,phi_o_deg,R,G,B"


@pytest.mark.parametrize("data, where, what", [
    (_csv("theta_i,phi_i,theta_o,R,G,B"), "line 1 (header)", "no phi_o column"),
    (_csv("theta_i,phi_i,theta_o,phi_o"), "line 1 (header)", "no channel columns"),
    (_csv(HEADER, rows=[*ROWS_DEG, (1, 0, 1, 1, 1, "x1", 1)]), "line 5, column 6 (G)", "expected a number"),
    (_csv(HEADER, rows=[*ROWS_DEG, (1, 0, 1, 1, 1)]), "line 5", "expected 7 fields, found 5"),
    (_csv(HEADER, rows=[(100, 0, 1, 1, 1, 1, 1)]), "line 2, column 1 (theta_i_deg)", "not in [0, 90]"),
    (_csv(HEADER, rows=[(10, 0, -5, 1, 1, 1, 1)]), "line 2, column 3 (theta_o_deg)", "not in [0, 90]"),
    (_csv(HEADER, rows=[(10, 0, 5, 500, 1, 1, 1)]), "line 2, column 4 (phi_o_deg)", "[-360, 360]"),
    (_csv(HEADER, rows=[(10, 0, "nan", 5, 1, 1, 1)]), "line 2, column 3 (theta_o_deg)", "not a finite"),
    (_csv(HEADER, comments="# units: gradians\n"), "line 1", "not understood"),
    (_csv(HEADER, comments="# units: radians\n"), "line 2", "column names say degrees"),
    (_csv(HEADER, comments="# values: radiance\n"), "line 1", "expected brdf or brdf_cos"),
    (_csv("theta_i theta_o"), "line 1", "no delimiter"),
    (b"# only: comments\n", None, "no header row"),
    (b"theta_i,phi_i,theta_o,phi_o,R\n\n", None, "no data rows"),
    (b"theta_i,phi_i,theta_o,phi_o,R\n1,\x00", "byte 32", "binary data"),
])
def test_bad_files(data, where, what):
    with pytest.raises(FormatError) as exc:
        gonio_csv.read(data, "bad.csv")
    msg = str(exc.value)
    assert msg.startswith(f"bad.csv: {where}:" if where else "bad.csv"), msg
    assert what in msg, msg


def test_windows_export_bom_crlf_quotes():
    text = ('\ufeff"theta_i_deg";"phi_i_deg";"theta_o_deg";"phi_o_deg";"R";"G";"B"\r\n'
            "30;0;30;180;0.5;0.4;0.3\r\n")
    m = gonio_csv.read(text.encode("utf-8"), "win.csv")
    np.testing.assert_array_equal(m.angles, np.radians([[30, 0, 30, 180]]))
    np.testing.assert_array_equal(m.values, [[0.5, 0.4, 0.3]])
