"""Tests of brdfdb.io.rgl: the tensor_file parser, the field checks and the reader contract.

The evaluation of the tables against Mitsuba 3 is tests/tabulated/test_rgl.py.
"""

from __future__ import annotations

import struct
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from brdfdb.errors import BrdfdbError, FormatError
from brdfdb.grids import MERL_SIZE
from brdfdb.io import rgl
from tests.io.rgl_support import (
    RGL_FILES,
    fields_of,
    header_entry_at,
    rgl_dir,
    write_tensor_file,
)


def test_header_fields(shared_data: Path) -> None:
    for file_name, description in RGL_FILES.items():
        path = rgl_dir(shared_data) / file_name
        material = rgl.RGLMaterial.from_bytes(path.read_bytes(), str(path))
        assert material.description == description  # README table of ../shared/data
        assert material.is_isotropic and material.jacobian
        assert material.theta_i.shape == (8,) and material.phi_i.shape == (1,)
        assert material.theta_i[0] == 0.0 and abs(material.theta_i[-1] - np.pi / 2) < 1e-6
        assert material.valid_bits is not None and material.valid_bits.shape == (1, 8, 32, 32)


def test_sniff(shared_data: Path) -> None:
    data = (rgl_dir(shared_data) / "paper_white_rgb.bsdf").read_bytes()
    assert rgl.sniff(data[:4096])
    assert not rgl.sniff(b"#ASTM E1392\nNUM_POINTS 3\n")
    assert not rgl.sniff(b"")


# --- reader contract --------------------------------------------------------------------------

@pytest.mark.parametrize("grid", ["native", "merl"])
def test_read_grids(shared_data: Path, grid: str) -> None:
    path = rgl_dir(shared_data) / "cc_ibiza_sunset_rgb.bsdf"
    m = rgl.read(path.read_bytes(), str(path), grid=grid)
    n = MERL_SIZE if grid == "merl" else 8 * 1 * 90 * 180
    assert m.values.shape == (n, 3) and m.angles.shape == (n, 4) and m.weights.shape == (n,)
    assert m.grid == grid and m.channels.kind == "rgb" and m.channels.rgb_space == "sRGB"
    assert np.all(np.isfinite(m.values))
    assert np.any(m.values[m.valid] < 0.0)  # out-of-gamut colour, kept as the file has it
    assert np.all(m.values[~m.valid] == 0.0)
    assert m.valid.mean() > 0.5
    assert np.all(m.weights > 0) and abs(m.weights.mean() - 1.0) < 1e-12
    assert m.description == RGL_FILES[path.name] == m.metadata["description"]
    assert m.metadata["tensor_file_version"] == "1.0" and "rgb:float32[1x8x3x32x32]" in m.metadata["fields"]
    # Angles reproduce the evaluated directions: re-evaluating a few samples gives the stored values.
    material = rgl.RGLMaterial.from_bytes(path.read_bytes(), str(path))
    pick = np.flatnonzero(m.valid[:, 0])[:: max(1, n // 500)]
    wi, wo = m.directions()
    np.testing.assert_allclose(material.eval(wi[pick], wo[pick]), m.values[pick], rtol=1e-12, atol=0)


def test_read_rejects_unknown_grid_and_options(shared_data: Path) -> None:
    path = rgl_dir(shared_data) / "paper_white_rgb.bsdf"
    data = path.read_bytes()
    with pytest.raises(BrdfdbError, match=r"paper_white_rgb\.bsdf: unknown grid 'polar'"):
        rgl.read(data, str(path), grid="polar")
    with pytest.raises(BrdfdbError, match=r"unknown reader option\(s\) spectral; known: grid, max_samples"):
        rgl.read(data, str(path), spectral=True)


# --- bad files --------------------------------------------------------------------------------

@pytest.fixture
def good_file(shared_data: Path) -> bytes:
    return (rgl_dir(shared_data) / "paper_white_rgb.bsdf").read_bytes()


def _expect_format_error(data: bytes, byte_offset: int | None = None, match: str = "") -> FormatError:
    with pytest.raises(FormatError) as info:
        rgl.RGLMaterial.from_bytes(data, "bad.bsdf")
    msg = str(info.value)
    assert msg.startswith("bad.bsdf: ") and "\n" not in msg
    if byte_offset is not None:
        assert f"byte {byte_offset}:" in msg, msg
    assert match in msg, msg
    return info.value


def test_bad_magic(good_file: bytes) -> None:
    _expect_format_error(b"tensor_fila\x00" + good_file[12:], 0, "not an RGL tensor file")
    _expect_format_error(b"", 0, "truncated")


def test_bad_version(good_file: bytes) -> None:
    _expect_format_error(good_file[:12] + bytes([2, 0]) + good_file[14:], 12, "version 2.0")


def test_unknown_dtype_code(good_file: bytes) -> None:
    f = fields_of(good_file)
    data = write_tensor_file(f, codes={"sigma": 42})
    at = header_entry_at(good_file, "sigma") + 4 + len("sigma")
    _expect_format_error(data, at, "unknown dtype code 42")


def test_offset_past_end(good_file: bytes) -> None:
    at = header_entry_at(good_file, "ndf")
    offset_pos = at + 2 + 3 + 2 + 1
    bad = bytearray(good_file)
    bad[offset_pos:offset_pos + 8] = struct.pack("<Q", len(good_file) - 100)
    _expect_format_error(bytes(bad), at, "past the end")
    bad[offset_pos:offset_pos + 8] = struct.pack("<Q", 2**64 - 1)
    _expect_format_error(bytes(bad), at, "past the end")


def test_huge_claimed_shape_is_refused_without_allocation(good_file: bytes) -> None:
    at = header_entry_at(good_file, "vndf")
    shape_pos = at + 2 + 4 + 2 + 1 + 8
    for shape in [(10**6, 10**6, 1, 1), (2**63, 2**63, 2**63, 2**63)]:
        bad = bytearray(good_file)
        bad[shape_pos:shape_pos + 32] = struct.pack("<4Q", *shape)
        tracemalloc.start()
        _expect_format_error(bytes(bad), at, "past the end")
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        assert peak < 50 * 2**20  # far below the 4 TB a 10^12-entry float32 array would take


def test_truncated_file(good_file: bytes) -> None:
    # Inside the fixed header, inside a field header, and inside the data of the last fields.
    _expect_format_error(good_file[:15], 14, "truncated")
    _expect_format_error(good_file[:40], 38, "truncated while reading the shape of field 'version'")
    last = list(rgl.parse_tensor_file(good_file, "x").fields.values())[-1]
    _expect_format_error(good_file[:-10], last.header_at, f"field {last.name!r} claims")


def test_missing_and_mistyped_fields(good_file: bytes) -> None:
    f = fields_of(good_file)
    no_rgb = {k: v for k, v in f.items() if k != "rgb"}
    _expect_format_error(write_tensor_file(no_rgb), None, "field 'rgb' is missing")
    f64 = dict(f, ndf=f["ndf"].astype(np.float64))
    _expect_format_error(write_tensor_file(f64), None, "field 'ndf' is float64[2x128]")
    wrong = dict(f, rgb=f["rgb"][:, :4].copy())
    _expect_format_error(write_tensor_file(wrong), None, "field 'rgb' has shape (1, 4, 3, 32, 32)")
    unsorted = dict(f, theta_i=f["theta_i"][::-1].copy())
    _expect_format_error(write_tensor_file(unsorted), None, "strictly increasing")


def test_duplicate_field(good_file: bytes) -> None:
    f = fields_of(good_file)
    items = [*f.items(), ("ndf", f["ndf"])]
    at = 18 + sum(2 + len(n) + 2 + 1 + 8 + 8 * a.ndim for n, a in f.items())
    _expect_format_error(write_tensor_file(items), at, "duplicate field 'ndf'")


def test_read_error_names_the_file(good_file: bytes) -> None:
    with pytest.raises(FormatError, match=r"^/some/dir/x\.bsdf: byte 0: not an RGL tensor file"):
        rgl.read(b"not a tensor file at all", "/some/dir/x.bsdf")


def test_values_are_recorded_as_converted_from_brdf_cos(shared_data):
    """The tensor holds f cos(theta_o) (powitacq_rgb); the stored values are f, and the record says so."""
    from brdfdb.measurement import BRDF_COS_CONVERTED

    m = rgl.read((shared_data / "rgl_epfl" / "paper_white_rgb.bsdf").read_bytes(), "paper_white_rgb.bsdf")
    assert m.source.value_semantics == BRDF_COS_CONVERTED


def test_the_reader_knows_no_model() -> None:
    """DESIGN.md: a reader never knows a model. The RGL reader evaluates its tables through
    brdfdb.tabulated.rgl, which loads nothing of brdfdb.models."""
    import subprocess
    import sys

    code = ("import sys, brdfdb.io, brdfdb.io.rgl; "
            "print(sorted(m for m in sys.modules if m.startswith(('brdfdb.models', 'brdfdb.tabulated.'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "['brdfdb.tabulated.rgl']"


def test_an_anisotropic_file_is_read_4d_and_stored_as_anisotropic(tmp_path: Path) -> None:
    """A tabulated anisotropic GGX (symmetry 4): the native grid is every (phi_i, theta_i) of the
    file times the outgoing grid, flagged anisotropic by the format, and the store keeps the flag."""
    from brdfdb.store import Store
    from tests.io.aniso_brdf import aniso_ggx

    phi_i = [-180.0, -150.0, -120.0, -90.0]
    data = rgl.tabulate(aniso_ggx(), [20.0, 50.0], "aniso", phi_i_deg=phi_i)
    m = rgl.read(data, "aniso.bsdf")
    assert (m.isotropic, m.isotropy_basis, m.tangent_phi) == (False, "format", 0.0)
    assert m.metadata["isotropic"] == "False"
    assert m.n_samples == len(phi_i) * 2 * rgl.native_outgoing_count()
    azimuths = np.unique(np.round(np.mod(np.degrees(m.angles[:, 1]), 360.0), 3))  # -180 reads as 180
    np.testing.assert_allclose(azimuths, np.sort(np.mod(phi_i, 360.0)))
    wi, wo = m.directions()
    table = rgl.RGLMaterial.from_bytes(data, "aniso.bsdf")
    pick = np.arange(0, m.n_samples, 997)
    # directions rebuilt from the stored angles: float64 round-off only
    np.testing.assert_allclose(m.values[pick], np.where(m.valid[pick], table.eval(wi[pick], wo[pick]), 0.0),
                               rtol=1e-9)
    m.source.sha256 = "a" * 64
    with Store(tmp_path / "s.sqlite") as s:
        s.ingest(m)
        back = s.load("aniso")
        entry = s.summary("aniso")
    assert (back.isotropic, back.isotropy_basis) == (False, "format")
    assert (entry.isotropic, entry.isotropy_basis) == (False, "format")
    iso = rgl.read(rgl.tabulate(aniso_ggx(), [20.0], "iso"), "iso.bsdf")
    assert (iso.isotropic, iso.isotropy_basis) == (True, "format")
