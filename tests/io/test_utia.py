"""UTIA BRDF reader on files written here from known BRDFs (no real UTIA file is in shared/data).

References: the layout is that of the UTIA database's loader (J. Filip's TBRDF.cpp, as adapted
in ALTA's data_utia plugin and in A. Sztrajman's read_brdf.py): value
Bd[isp*nr*nc + nc*(npi*iti + ipi) + npv*itv + ipv], nti = ntv = 6 elevations of 15 deg,
npi = npv = 48 azimuths of 7.5 deg, nr = npi*nti, nc = npv*ntv; the EXR form holds the same
288 x 288 image per channel, pixel (row, column) = (nc index, position in the row). The tests
compute every angle from that formula, not from the reader's grid. The known BRDF is the
anisotropic GGX of tests/io/aniso_brdf.py.
"""

from __future__ import annotations

import io
import struct
from pathlib import Path

import numpy as np
import pytest

from brdfdb.cli.main import main
from brdfdb.errors import BrdfdbError, FormatError
from brdfdb.geometry import spherical_to_vector
from brdfdb.io import read_measurement, utia
from brdfdb.store import Store
from tests.conftest import store_state
from tests.io.aniso_brdf import aniso_ggx

NTI = NTV = 6
NPI = NPV = 48
STEP_T, STEP_P = 15.0, 7.5
NR, NC = NPI * NTI, NPV * NTV


def loader_index(isp: int, iti: int, ipi: int, itv: int, ipv: int) -> int:
    """TBRDF.cpp's flat index of one value."""
    return isp * NR * NC + NC * (NPI * iti + ipi) + NPV * itv + ipv


def truth_planes() -> np.ndarray:
    """(3, 288, 288) values of the known BRDF, placed by the loader's index formula."""
    flat = np.zeros(3 * NR * NC)
    f = aniso_ggx()
    for iti in range(NTI):
        for ipi in range(NPI):
            wi = spherical_to_vector(np.radians(STEP_T * iti), np.radians(STEP_P * ipi))
            for itv in range(NTV):
                ipv = np.arange(NPV)
                wo = spherical_to_vector(np.full(NPV, np.radians(STEP_T * itv)), np.radians(STEP_P * ipv))
                v = f(np.broadcast_to(wi, wo.shape), wo)
                for isp in range(3):
                    flat[[loader_index(isp, iti, ipi, itv, k) for k in ipv]] = v[:, isp]
    return flat.reshape(3, NR, NC)


@pytest.fixture(scope="module")
def planes() -> np.ndarray:
    return truth_planes()


def _exr(planes: np.ndarray, dtype: type = np.float32, names: str = "RGB",
         compression: str = "ZIP_COMPRESSION") -> bytes:
    """An EXR file written by the OpenEXR library itself (not by the module under test)."""
    import OpenEXR

    chans = {c: np.ascontiguousarray(planes[k], dtype=dtype) for k, c in enumerate(names)}
    buf = io.BytesIO()
    header = {"compression": getattr(OpenEXR, compression), "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, chans) as f:
        f.write(buf)
    return buf.getvalue()


def _read(tmp_path: Path, data: bytes, name: str):
    path = tmp_path / name
    path.write_bytes(data)
    return read_measurement(path)


# --- layout and values --------------------------------------------------------------------------

def test_raw_file_is_read_in_the_loaders_order(tmp_path: Path, planes: np.ndarray) -> None:
    raw = np.ascontiguousarray(planes, dtype="<f8").tobytes()
    assert len(raw) == 1_990_656
    m = _read(tmp_path, raw, "m001_brushed.bin")
    assert (m.source.format, m.grid, m.n_samples, m.name) == ("utia", "utia", 82_944, "m001_brushed")
    assert (m.isotropic, m.isotropy_basis, m.tangent_phi) == (False, "format", 0.0)
    # Every sample's angles decoded from the loader's row/column formula, and its value.
    k = np.arange(m.n_samples)
    row, col = k // NC, k % NC
    expect = np.radians(np.column_stack([STEP_T * (row // NPI), STEP_P * (row % NPI),
                                         STEP_T * (col // NPV), STEP_P * (col % NPV)]))
    np.testing.assert_array_equal(m.angles, expect)
    np.testing.assert_array_equal(m.values, planes.reshape(3, -1).T)
    assert m.valid.all()
    # The known BRDF itself, at the reader's own angles (so also the frame: phi from +x).
    np.testing.assert_allclose(m.values, aniso_ggx()(*m.directions()), rtol=1e-12)
    assert m.weights.shape == (82_944,) and m.weights.mean() == pytest.approx(1.0)
    assert m.weights[0] < m.weights[NPV]  # the cap at the normal is smaller than the 15 deg band


@pytest.mark.parametrize(("dtype", "rtol"), [(np.float32, 1e-7), (np.float16, 1e-3)])
def test_exr_file_is_the_same_image(tmp_path: Path, planes: np.ndarray, dtype: type, rtol: float) -> None:
    m = _read(tmp_path, _exr(planes, dtype), "m001_brushed.exr")
    raw = read_measurement(_write(tmp_path / "same.bin", np.ascontiguousarray(planes, "<f8").tobytes()))
    np.testing.assert_array_equal(m.angles, raw.angles)
    np.testing.assert_allclose(m.values, raw.values, rtol=rtol)
    assert m.metadata["utia.form"].startswith("OpenEXR") and not m.isotropic


def _write(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


def test_the_writers_make_what_the_loader_reads(planes: np.ndarray) -> None:
    """``tabulate`` (raw and EXR) puts a BRDF where the loader's index formula finds it."""
    raw = utia.tabulate(aniso_ggx(), "raw")
    np.testing.assert_allclose(np.frombuffer(raw, "<f8").reshape(planes.shape), planes, rtol=1e-12)
    back = utia.read(utia.tabulate(aniso_ggx(), "exr"), "x.exr")
    np.testing.assert_allclose(back.values, planes.reshape(3, -1).T, rtol=1e-7)
    assert utia.read(utia.write_exr(back.values, "half"), "h.exr").values.dtype == np.float64


def test_anisotropic_values_really_depend_on_phi_i(planes: np.ndarray) -> None:
    """The same theta_i, theta_o, phi_o - phi_i at phi_i 0 and 90 deg: along the tangent the lobe
    is narrower (alpha_x < alpha_y), so off its peak it is darker (as the file holds it)."""
    m = utia.read(np.ascontiguousarray(planes, "<f8").tobytes(), "x.bin")
    at = {(r, c): i for i, (r, c) in enumerate(zip(*np.divmod(np.arange(m.n_samples), NC), strict=True))}
    a = at[(NPI * 3 + 0, NPV * 2 + 24)]  # theta_i 45, phi_i 0, theta_o 30, phi_o 180
    b = at[(NPI * 3 + 12, NPV * 2 + 36)]  # theta_i 45, phi_i 90, theta_o 30, phi_o 270
    assert m.values[b, 0] > 1.5 * m.values[a, 0]


def test_detected_by_suffix_and_content_and_ingested(tmp_path: Path, planes: np.ndarray, capsys) -> None:
    store = tmp_path / "s.sqlite"
    bin_path = _write(tmp_path / "brushed.bin", np.ascontiguousarray(planes, "<f8").tobytes())
    exr_path = _write(tmp_path / "satin.data", _exr(planes))  # EXR known by its magic, any suffix
    assert main(["ingest", str(bin_path), str(exr_path), "--store", str(store)]) == 0
    capsys.readouterr()
    with Store(store, read_only=True) as s:
        assert {e.name: (e.format, e.isotropic, e.isotropy_basis) for e in s.summaries()} == {
            "brushed": ("utia", False, "format"), "satin": ("utia", False, "format")}
        assert not s.load("brushed").isotropic
    assert main(["show", "brushed", "--store", str(store)]) == 0
    out = capsys.readouterr().out
    assert "isotropic" in out and "False" in out and "isotropy_basis" in out


# --- bad input ------------------------------------------------------------------------------------

def _one_line(exc: BrdfdbError, path: Path, where: str | None) -> str:
    text = str(exc)
    assert "\n" not in text and text.startswith(str(path))
    if where is not None:
        assert f": {where}:" in text
    return text


@pytest.mark.parametrize(("size", "where", "what"), [
    (1_990_656 - 1000, "byte 1989656", "truncated"),
    (663_552 + 16, "byte 663568", "in the G plane"),
    (1_990_656 + 8, "byte 1990656", "8 unexpected bytes after the B plane"),
])
def test_raw_file_of_the_wrong_size(tmp_path: Path, planes: np.ndarray, size: int, where: str,
                                    what: str) -> None:
    raw = np.ascontiguousarray(planes, "<f8").tobytes()
    data = raw[:size] if size <= len(raw) else raw + bytes(size - len(raw))
    path = _write(tmp_path / "bad.bin", data)
    with pytest.raises(FormatError) as exc:
        read_measurement(path)
    assert what in _one_line(exc.value, path, where)
    with pytest.raises(FormatError, match=what):  # the reader alone, on the bytes
        utia.read(data, str(path))


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_raw_value_is_named_at_its_byte_and_angles(tmp_path: Path, planes: np.ndarray,
                                                              bad: float) -> None:
    p = planes.copy()
    p.reshape(-1)[loader_index(1, 2, 4, 3, 24)] = bad  # G, theta_i 30, phi_i 30, theta_o 45, phi_o 180
    path = _write(tmp_path / "nan.bin", np.ascontiguousarray(p, "<f8").tobytes())
    with pytest.raises(FormatError) as exc:
        read_measurement(path)
    text = _one_line(exc.value, path, f"byte {8 * loader_index(1, 2, 4, 3, 24)}")
    assert "G at theta_i 30, phi_i 30, theta_o 45, phi_o 180 deg" in text
    assert ("NaN" if np.isnan(bad) else "infinite") in text


def test_nan_in_exr_is_named_at_its_pixel(tmp_path: Path, planes: np.ndarray) -> None:
    p = planes.copy()
    p[2, NPI * 5 + 1, NPV * 0 + 3] = np.nan  # B, theta_i 75, phi_i 7.5, theta_o 0, phi_o 22.5
    path = _write(tmp_path / "nan.exr", _exr(p))
    with pytest.raises(FormatError) as exc:
        read_measurement(path)
    assert "B at theta_i 75, phi_i 7.5, theta_o 0, phi_o 22.5 deg (row 241, column 3) is NaN" in \
        _one_line(exc.value, path, None)


def _exr_table_at(data: bytes) -> int:
    return utia._parse_exr_header(data, "x", len(data)).table_at


@pytest.mark.parametrize("cut", [0.5, 0.999])
def test_truncated_exr_is_named_at_its_byte(tmp_path: Path, planes: np.ndarray, cut: float) -> None:
    data = _exr(planes)
    short = data[: int(len(data) * cut)]
    path = _write(tmp_path / "short.exr", short)
    with pytest.raises(FormatError) as exc:
        read_measurement(path)
    text = _one_line(exc.value, path, None)
    assert "truncated" in text and ": byte " in text


def test_truncated_exr_header(tmp_path: Path, planes: np.ndarray) -> None:
    data = _exr(planes)
    path = _write(tmp_path / "head.exr", data[:60])
    with pytest.raises(FormatError) as exc:
        read_measurement(path)
    assert "truncated" in _one_line(exc.value, path, "byte 24")  # the channels attribute's size


def test_exr_of_the_wrong_size_or_channels(tmp_path: Path, planes: np.ndarray) -> None:
    path = _write(tmp_path / "small.exr", _exr(planes[:, :100, :120]))
    with pytest.raises(FormatError) as exc:
        read_measurement(path)
    text = _one_line(exc.value, path, None)
    assert "EXR image of 120 x 100 pixels; a UTIA file is 288 x 288" in text and ": byte " in text
    path = _write(tmp_path / "two.exr", _exr(planes[:2], names="RG"))
    with pytest.raises(FormatError) as exc:
        read_measurement(path)
    assert "missing B" in _one_line(exc.value, path, None)


def test_damaged_exr_pixel_data_is_one_line(tmp_path: Path, planes: np.ndarray, capfd) -> None:
    """The OpenEXR library reports a damaged chunk on the process's own stdout and stderr: the
    reader takes those words into its one-line error, and nothing else reaches the terminal."""
    data = bytearray(_exr(planes))
    first = struct.unpack_from("<Q", data, _exr_table_at(bytes(data)))[0]
    n = struct.unpack_from("<i", data, first + 4)[0]
    for k in range(first + 8, first + 8 + n):  # the first chunk's zlib stream, its extent kept
        data[k] ^= 0x5A
    path = _write(tmp_path / "damaged.exr", bytes(data))
    with pytest.raises(FormatError) as exc:
        read_measurement(path)
    text = _one_line(exc.value, path, None)
    assert "EXR pixel data cannot be decoded" in text and "CORRUPT_CHUNK" in text
    capfd.readouterr()
    assert main(["ingest", str(path), "--store", str(tmp_path / "s.sqlite")]) == 1
    out, err = capfd.readouterr()
    assert out == "" and err.count("\n") == 1 and err.startswith(f"brdfdb: {path}: EXR pixel data")


def test_exr_chunk_offset_outside_the_file(tmp_path: Path, planes: np.ndarray) -> None:
    data = bytearray(_exr(planes))
    at = _exr_table_at(bytes(data)) + 8 * 3
    struct.pack_into("<Q", data, at, len(data) + 10)
    path = _write(tmp_path / "offset.exr", bytes(data))
    with pytest.raises(FormatError) as exc:
        read_measurement(path)
    assert "EXR chunk 3 at byte offset" in _one_line(exc.value, path, f"byte {at}")


def test_a_bad_file_leaves_the_store_as_it_was(tmp_path: Path, planes: np.ndarray, capsys) -> None:
    store = tmp_path / "s.sqlite"
    good = _write(tmp_path / "good.bin", np.ascontiguousarray(planes, "<f8").tobytes())
    assert main(["ingest", str(good), "--store", str(store)]) == 0
    before = store_state(store)
    capsys.readouterr()
    bad = _write(tmp_path / "bad.bin", good.read_bytes()[:-8])
    assert main(["ingest", str(bad), "--store", str(store)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"brdfdb: {bad}: byte 1990648: truncated")
    assert store_state(store) == before


def test_unknown_option_and_sample_limit() -> None:
    raw = bytes(1_990_656)
    with pytest.raises(BrdfdbError, match=r"^x.bin: unknown reader option\(s\) grid; known: max_samples$"):
        utia.read(raw, "x.bin", grid="merl")
    with pytest.raises(FormatError, match="82,944 samples"):
        utia.read(raw, "x.bin", max_samples=1000)


@pytest.mark.parametrize("compression", ["NO_COMPRESSION", "RLE_COMPRESSION", "ZIPS_COMPRESSION",
                                         "PIZ_COMPRESSION", "PXR24_COMPRESSION"])
def test_exr_compressions(planes: np.ndarray, compression: str) -> None:
    """Each compression's chunk table (1 to 32 scan lines a chunk) is checked and decoded."""
    m = utia.read(_exr(planes, compression=compression), "c.exr")
    rtol = 1e-4 if compression == "PXR24_COMPRESSION" else 1e-7  # PXR24 keeps 24 bits of a float
    np.testing.assert_allclose(m.values, planes.reshape(3, -1).T, rtol=rtol)
