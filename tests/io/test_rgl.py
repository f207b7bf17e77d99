"""Tests of brdfdb.io.rgl: the tensor_file parser and the Dupuy & Jakob (2018) evaluation.

The reference for values is an independent implementation, Mitsuba 3's ``measured`` plugin
(variant ``scalar_rgb``), on the real files of ../shared/data/rgl_epfl and on synthetic
anisotropic files made from them. Mitsuba's ``eval(ctx, si, wo)`` returns f * cos(theta_o) with
``si.wi`` the file's incidence direction, which is our ``wi``; we divide by wo.z.
"""

from __future__ import annotations

import struct
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from brdfdb.errors import BrdfdbError, FormatError
from brdfdb.geometry import spherical_to_vector
from brdfdb.grids import MERL_SIZE
from brdfdb.io import rgl

RGL_FILES = {
    "paper_white_rgb.bsdf": "White A4 paper (160 gsm)",
    "cc_ibiza_sunset_rgb.bsdf": "TeckWrap vinyl wrapping film (Ibiza Sunset RD02)",
    "vch_golden_yellow_rgb.bsdf": "TeckWrap vinyl wrapping film (Golden Yellow VCH508N)",
    "colodur_napoli_4f_rgb.bsdf": "Coop Colodur wall paint sample swatch (Napoli 4F)",
}
N_PAIRS = 1000
REL_TOL = 1e-3  # float32 (Mitsuba) against float64 (ours); measured worst is about 2e-4
VALUE_FLOOR = 1e-3  # sr^-1: below it relative error is float32 noise


def _rgl_dir(shared_data: Path) -> Path:
    d = shared_data / "rgl_epfl"
    if not d.is_dir():
        pytest.skip(f"{d} is not present")
    return d


def _hemisphere(rng: np.random.Generator, n: int) -> np.ndarray:
    """Uniform directions on the upper hemisphere."""
    z = rng.uniform(0.0, 1.0, n)
    phi = rng.uniform(-np.pi, np.pi, n)
    r = np.sqrt(1.0 - z * z)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def _mitsuba_brdf(path: Path, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """f (sr^-1) from Mitsuba 3 ``measured``, pair by pair, as it returns them (negatives too)."""
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    bsdf = mi.load_dict({"type": "measured", "filename": str(path)})
    ctx, si = mi.BSDFContext(), mi.SurfaceInteraction3f()
    out = np.zeros((wi.shape[0], 3))
    for k in range(wi.shape[0]):
        si.wi = mi.Vector3f(*wi[k])
        out[k] = np.array(bsdf.eval(ctx, si, mi.Vector3f(*wo[k]))) / wo[k, 2]
    return out


def _worst_relative(ours: np.ndarray, ref: np.ndarray) -> tuple[float, int]:
    big = ref > VALUE_FLOOR
    rel = np.abs(ours[big] - ref[big]) / ref[big]
    return float(rel.max()), int(big.sum())


# --- tensor_file writer for synthetic and broken files ---------------------------------------

def _write_tensor_file(fields: dict[str, np.ndarray] | list[tuple[str, np.ndarray]],
                       codes: dict[str, int] | None = None) -> bytes:
    """A tensor_file (v1.0) holding ``fields`` in order; ``codes`` overrides dtype codes."""
    items = list(fields.items()) if isinstance(fields, dict) else list(fields)
    code_of = {np.dtype(v): k for k, v in rgl.DTYPES.items()}
    codes = codes or {}
    header_size = 12 + 2 + 4 + sum(2 + len(n) + 2 + 1 + 8 + 8 * a.ndim for n, a in items)
    header, blobs, offset = [], [], header_size
    for name, arr in items:
        arr = np.ascontiguousarray(arr, dtype=arr.dtype.newbyteorder("<"))
        code = codes.get(name, code_of[arr.dtype.newbyteorder("<")])
        shape = struct.pack(f"<{arr.ndim}Q", *arr.shape)
        header.append(struct.pack("<H", len(name)) + name.encode()
                      + struct.pack("<HBQ", arr.ndim, code, offset) + shape)
        blobs.append(arr.tobytes())
        offset += len(blobs[-1])
    return rgl.MAGIC + bytes([1, 0]) + struct.pack("<I", len(items)) + b"".join(header) + b"".join(blobs)


def _fields_of(data: bytes) -> dict[str, np.ndarray]:
    return {k: v.array.copy() for k, v in rgl.parse_tensor_file(data, "x").fields.items()}


def _header_entry_at(data: bytes, name: str) -> int:
    return rgl.parse_tensor_file(data, "x").fields[name].header_at


# --- agreement with Mitsuba 3 -----------------------------------------------------------------

@pytest.mark.parametrize(("seed", "file_name"), list(enumerate(sorted(RGL_FILES))))
def test_eval_matches_mitsuba(shared_data: Path, seed: int, file_name: str) -> None:
    path = _rgl_dir(shared_data) / file_name
    material = rgl.RGLMaterial.from_bytes(path.read_bytes(), str(path))
    gen = np.random.default_rng(20181204 + seed)
    wi, wo = _hemisphere(gen, N_PAIRS), _hemisphere(gen, N_PAIRS)
    ours = material.eval(wi, wo)
    ref = _mitsuba_brdf(path, wi, wo)
    worst, n = _worst_relative(ours, ref)
    print(f"{file_name}: worst relative error {worst:.3e} over {n} values > {VALUE_FLOOR} sr^-1")
    assert n > 500  # the comparison really covers most pairs
    assert worst < REL_TOL
    assert np.all(np.isfinite(ours))
    # Everywhere, negatives included: within the float32 tolerance of the larger magnitude.
    np.testing.assert_allclose(ours, ref, rtol=REL_TOL, atol=REL_TOL * VALUE_FLOOR)


#: Shared files whose RGB tables go below 0 (out-of-gamut spectra): share of negative table entries.
NEGATIVE_FILES = {"cc_ibiza_sunset_rgb.bsdf": 0.030, "vch_golden_yellow_rgb.bsdf": 0.045}


@pytest.mark.parametrize("file_name", sorted(NEGATIVE_FILES))
def test_negative_values_are_kept_as_mitsuba_reads_them(shared_data: Path, file_name: str) -> None:
    """Out-of-gamut entries: Mitsuba's ``measured`` (the reference) returns them negative, and so
    do we; clamping them at 0 (the reader's earlier behaviour) differs from Mitsuba."""
    path = _rgl_dir(shared_data) / file_name
    data = path.read_bytes()
    material = rgl.RGLMaterial.from_bytes(data, str(path))
    table = material.fields["rgb"].array
    assert np.mean(table < 0) == pytest.approx(NEGATIVE_FILES[file_name], abs=2e-3)
    gen = np.random.default_rng(7)
    wi, wo = _hemisphere(gen, 4000), _hemisphere(gen, 4000)
    ours = material.eval(wi, wo)
    neg = np.flatnonzero((ours < -VALUE_FLOOR).any(axis=1))
    assert neg.size >= 5  # the sweep really meets negative values
    ref = _mitsuba_brdf(path, wi[neg], wo[neg])
    assert np.all(ref.min(axis=1) < 0)
    np.testing.assert_allclose(ours[neg], ref, rtol=REL_TOL, atol=REL_TOL * VALUE_FLOOR)
    # Read onto a grid, the negatives stay, counted as valid values.
    m = rgl.read(data, str(path))
    assert np.count_nonzero(m.valid & (m.values < 0)) > 0.001 * m.values.size


def _anisotropic_variant(base: bytes, phi_i: np.ndarray, jacobian: int) -> bytes:
    """A file with several phi_i slices made by smoothly reshaping the isotropic tables."""
    f = _fields_of(base)
    n_phi = phi_i.size
    vndf, lum, rgb = f["vndf"][0], f["luminance"][0], f["rgb"][0]
    y = np.linspace(0.0, 1.0, vndf.shape[-2])[:, None]
    f["phi_i"] = phi_i.astype(np.float32)
    f["vndf"] = np.stack([vndf * (1.0 + 0.6 * p / n_phi * np.cos(2 * np.pi * y + p)) for p in range(n_phi)]
                         ).astype(np.float32)
    f["luminance"] = np.stack([lum] * n_phi).astype(np.float32)
    f["rgb"] = np.stack([rgb * (1.0 + 0.4 * p) for p in range(n_phi)]).astype(np.float32)
    f["ndf"] = (f["ndf"] * np.array([[1.0], [1.7]])).astype(np.float32)
    f["sigma"] = (f["sigma"] * np.array([[1.0], [1.3]])).astype(np.float32)
    f["jacobian"] = np.array([jacobian], dtype=np.uint8)
    return _write_tensor_file(f)


@pytest.mark.parametrize(("phi_deg", "jacobian"), [((-180, -60, 60, 180), 1), ((-180, -90, 0), 1),
                                                    ((-180, -135, -90), 0)])
def test_anisotropic_eval_matches_mitsuba(shared_data: Path, tmp_path: Path, phi_deg: tuple[int, ...],
                                          jacobian: int) -> None:
    """Azimuth-dependent tables, folding (reduction 1, 2, 4) and the jacobian flag off."""
    base = (_rgl_dir(shared_data) / "paper_white_rgb.bsdf").read_bytes()
    data = _anisotropic_variant(base, np.radians(np.array(phi_deg, dtype=np.float64)), jacobian)
    path = tmp_path / "aniso.bsdf"
    path.write_bytes(data)
    material = rgl.RGLMaterial.from_bytes(data, str(path))
    assert not material.is_isotropic
    assert material.reduction == round(360 / (phi_deg[-1] - phi_deg[0]))
    gen = np.random.default_rng(7)
    wi, wo = _hemisphere(gen, N_PAIRS // 2), _hemisphere(gen, N_PAIRS // 2)
    ours = material.eval(wi, wo)
    ref = _mitsuba_brdf(path, wi, wo)
    worst, n = _worst_relative(ours, ref)
    print(f"anisotropic phi_i={phi_deg} jacobian={jacobian}: worst relative error {worst:.3e} ({n} values)")
    assert n > 250
    assert worst < REL_TOL


# --- evaluation properties --------------------------------------------------------------------

def test_zero_below_horizon_and_shapes(shared_data: Path, rng: np.random.Generator) -> None:
    path = _rgl_dir(shared_data) / "paper_white_rgb.bsdf"
    material = rgl.RGLMaterial.from_bytes(path.read_bytes(), str(path))
    wi, wo = _hemisphere(rng, 50), _hemisphere(rng, 50)
    below = wo * np.array([1.0, 1.0, -1.0])
    assert np.all(material.eval(wi, below) == 0.0)
    assert np.all(material.eval(below, wo) == 0.0)
    out = material.eval(wi, wo)
    assert out.shape == (50, 3) and out.dtype == np.float64
    assert np.all(out > 0.0)  # white paper reflects everywhere above the horizon
    # One pair at a time gives the same as the vectorised call.
    np.testing.assert_allclose(material.eval(wi[3], wo[3])[0], out[3], rtol=1e-14)


def test_header_fields(shared_data: Path) -> None:
    for file_name, description in RGL_FILES.items():
        path = _rgl_dir(shared_data) / file_name
        material = rgl.RGLMaterial.from_bytes(path.read_bytes(), str(path))
        assert material.description == description  # README table of ../shared/data
        assert material.is_isotropic and material.jacobian
        assert material.theta_i.shape == (8,) and material.phi_i.shape == (1,)
        assert material.theta_i[0] == 0.0 and abs(material.theta_i[-1] - np.pi / 2) < 1e-6
        assert material.valid_bits is not None and material.valid_bits.shape == (1, 8, 32, 32)


def test_sniff(shared_data: Path) -> None:
    data = (_rgl_dir(shared_data) / "paper_white_rgb.bsdf").read_bytes()
    assert rgl.sniff(data[:4096])
    assert not rgl.sniff(b"#ASTM E1392\nNUM_POINTS 3\n")
    assert not rgl.sniff(b"")


# --- reader contract --------------------------------------------------------------------------

@pytest.mark.parametrize("grid", ["native", "merl"])
def test_read_grids(shared_data: Path, grid: str) -> None:
    path = _rgl_dir(shared_data) / "cc_ibiza_sunset_rgb.bsdf"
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
    path = _rgl_dir(shared_data) / "paper_white_rgb.bsdf"
    data = path.read_bytes()
    with pytest.raises(BrdfdbError, match=r"paper_white_rgb\.bsdf: unknown grid 'polar'"):
        rgl.read(data, str(path), grid="polar")
    with pytest.raises(BrdfdbError, match="unknown option"):
        rgl.read(data, str(path), spectral=True)


# --- bad files --------------------------------------------------------------------------------

@pytest.fixture
def good_file(shared_data: Path) -> bytes:
    return (_rgl_dir(shared_data) / "paper_white_rgb.bsdf").read_bytes()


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
    f = _fields_of(good_file)
    data = _write_tensor_file(f, codes={"sigma": 42})
    at = _header_entry_at(good_file, "sigma") + 4 + len("sigma")
    _expect_format_error(data, at, "unknown dtype code 42")


def test_offset_past_end(good_file: bytes) -> None:
    at = _header_entry_at(good_file, "ndf")
    offset_pos = at + 2 + 3 + 2 + 1
    bad = bytearray(good_file)
    bad[offset_pos:offset_pos + 8] = struct.pack("<Q", len(good_file) - 100)
    _expect_format_error(bytes(bad), at, "past the end")
    bad[offset_pos:offset_pos + 8] = struct.pack("<Q", 2**64 - 1)
    _expect_format_error(bytes(bad), at, "past the end")


def test_huge_claimed_shape_is_refused_without_allocation(good_file: bytes) -> None:
    at = _header_entry_at(good_file, "vndf")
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
    f = _fields_of(good_file)
    no_rgb = {k: v for k, v in f.items() if k != "rgb"}
    _expect_format_error(_write_tensor_file(no_rgb), None, "field 'rgb' is missing")
    f64 = dict(f, ndf=f["ndf"].astype(np.float64))
    _expect_format_error(_write_tensor_file(f64), None, "field 'ndf' is float64[2x128]")
    wrong = dict(f, rgb=f["rgb"][:, :4].copy())
    _expect_format_error(_write_tensor_file(wrong), None, "field 'rgb' has shape (1, 4, 3, 32, 32)")
    unsorted = dict(f, theta_i=f["theta_i"][::-1].copy())
    _expect_format_error(_write_tensor_file(unsorted), None, "strictly increasing")


def test_duplicate_field(good_file: bytes) -> None:
    f = _fields_of(good_file)
    items = [*f.items(), ("ndf", f["ndf"])]
    at = 18 + sum(2 + len(n) + 2 + 1 + 8 + 8 * a.ndim for n, a in f.items())
    _expect_format_error(_write_tensor_file(items), at, "duplicate field 'ndf'")


def test_read_error_names_the_file(good_file: bytes) -> None:
    with pytest.raises(FormatError, match=r"^/some/dir/x\.bsdf: byte 0: not an RGL tensor file"):
        rgl.read(b"not a tensor file at all", "/some/dir/x.bsdf")


def test_values_are_recorded_as_converted_from_brdf_cos(shared_data):
    """The tensor holds f cos(theta_o) (powitacq_rgb); the stored values are f, and the record says so."""
    from brdfdb.measurement import BRDF_COS_CONVERTED

    m = rgl.read((shared_data / "rgl_epfl" / "paper_white_rgb.bsdf").read_bytes(), "paper_white_rgb.bsdf")
    assert m.source.value_semantics == BRDF_COS_CONVERTED


def test_tabulated_file_is_read_alike_by_mitsuba_and_us(tmp_path: Path, rng: np.random.Generator) -> None:
    """A file written by ``tabulate`` is a valid RGL file: Mitsuba's ``measured`` plugin (independent
    reader) and ours agree on it, and both reproduce the tabulated BRDF up to table interpolation."""
    from brdfdb.models import get_model

    model = get_model("blinn1977:normalized")
    params = {"kd": [0.3, 0.2, 0.1], "ks": [0.2, 0.2, 0.2], "n": 20.0}
    data = rgl.tabulate(lambda wi, wo: model.eval(params, wi, wo), [0, 20, 40, 60, 80], "tabulated")
    path = tmp_path / "tab.bsdf"
    path.write_bytes(data)
    wi = np.tile(spherical_to_vector(np.radians(np.float32(40.0)), 0.0), (200, 1))
    wo = _hemisphere(rng, 200)
    ours = rgl.RGLMaterial.from_bytes(data, path.name).eval(wi, wo)
    worst, _ = _worst_relative(ours, _mitsuba_brdf(path, wi, wo))
    assert worst < 1e-4
    # bilinear on a 32 x 32 half-vector table of f cos(theta_o): dividing the cosine back out
    # magnifies the interpolation error toward the horizon, so compare up to 75 degrees
    inner = wo[:, 2] > np.cos(np.radians(75.0))
    np.testing.assert_allclose(ours[inner], model.eval(params, wi, wo)[inner], rtol=0.05)
    assert rgl.read(data, "tab.bsdf").description == "tabulated"


def test_tabulated_negative_entries_are_read_alike_by_mitsuba_and_us(tmp_path: Path,
                                                                      rng: np.random.Generator) -> None:
    """A table with negative entries (written by ``tabulate``): Mitsuba's ``measured`` returns the
    negatives, and so do we, to float32 round-off."""
    def brdf(wi: np.ndarray, wo: np.ndarray) -> np.ndarray:  # red goes below 0 away from the normal
        return np.column_stack([0.3 - 0.5 * (1 - wo[:, 2]), np.full(len(wo), 0.2), np.full(len(wo), 0.1)])

    data = rgl.tabulate(brdf, [0, 30, 60], "negative red")
    path = tmp_path / "neg.bsdf"
    path.write_bytes(data)
    wi = np.tile(spherical_to_vector(np.radians(np.float32(30.0)), 0.0), (300, 1))
    wo = _hemisphere(rng, 300)
    ours = rgl.RGLMaterial.from_bytes(data, path.name).eval(wi, wo)
    ref = _mitsuba_brdf(path, wi, wo)
    assert np.mean(ref[:, 0] < 0) > 0.1
    np.testing.assert_allclose(ours, ref, rtol=REL_TOL, atol=REL_TOL * VALUE_FLOOR)

