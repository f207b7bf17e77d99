"""Tests of brdfdb.tabulated.rgl: the Dupuy & Jakob (2018) evaluation of RGL tables.

The reference for values is an independent implementation, Mitsuba 3's ``measured`` plugin
(variant ``scalar_rgb``), on the real files of ../shared/data/rgl_epfl, on synthetic anisotropic
files made from them and on files written by ``brdfdb.io.rgl.tabulate``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from brdfdb.geometry import spherical_to_vector
from brdfdb.io import rgl
from tests.io.rgl_support import (
    N_PAIRS,
    REL_TOL,
    RGL_FILES,
    VALUE_FLOOR,
    fields_of,
    hemisphere,
    mitsuba_brdf,
    rgl_dir,
    worst_relative,
    write_tensor_file,
)

# --- agreement with Mitsuba 3 -----------------------------------------------------------------

@pytest.mark.parametrize(("seed", "file_name"), list(enumerate(sorted(RGL_FILES))))
def test_eval_matches_mitsuba(shared_data: Path, seed: int, file_name: str) -> None:
    path = rgl_dir(shared_data) / file_name
    material = rgl.RGLMaterial.from_bytes(path.read_bytes(), str(path))
    gen = np.random.default_rng(20181204 + seed)
    wi, wo = hemisphere(gen, N_PAIRS), hemisphere(gen, N_PAIRS)
    ours = material.eval(wi, wo)
    ref = mitsuba_brdf(path, wi, wo)
    worst, n = worst_relative(ours, ref)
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
    path = rgl_dir(shared_data) / file_name
    data = path.read_bytes()
    material = rgl.RGLMaterial.from_bytes(data, str(path))
    table = material.fields["rgb"].array
    assert np.mean(table < 0) == pytest.approx(NEGATIVE_FILES[file_name], abs=2e-3)
    gen = np.random.default_rng(7)
    wi, wo = hemisphere(gen, 4000), hemisphere(gen, 4000)
    ours = material.eval(wi, wo)
    neg = np.flatnonzero((ours < -VALUE_FLOOR).any(axis=1))
    assert neg.size >= 5  # the sweep really meets negative values
    ref = mitsuba_brdf(path, wi[neg], wo[neg])
    assert np.all(ref.min(axis=1) < 0)
    np.testing.assert_allclose(ours[neg], ref, rtol=REL_TOL, atol=REL_TOL * VALUE_FLOOR)
    # Read onto a grid, the negatives stay, counted as valid values.
    m = rgl.read(data, str(path))
    assert np.count_nonzero(m.valid & (m.values < 0)) > 0.001 * m.values.size


def _anisotropic_variant(base: bytes, phi_i: np.ndarray, jacobian: int) -> bytes:
    """A file with several phi_i slices made by smoothly reshaping the isotropic tables."""
    f = fields_of(base)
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
    return write_tensor_file(f)


@pytest.mark.parametrize(("phi_deg", "jacobian"), [((-180, -60, 60, 180), 1), ((-180, -90, 0), 1),
                                                    ((-180, -135, -90), 0)])
def test_anisotropic_eval_matches_mitsuba(shared_data: Path, tmp_path: Path, phi_deg: tuple[int, ...],
                                          jacobian: int) -> None:
    """Azimuth-dependent tables, folding (reduction 1, 2, 4) and the jacobian flag off."""
    base = (rgl_dir(shared_data) / "paper_white_rgb.bsdf").read_bytes()
    data = _anisotropic_variant(base, np.radians(np.array(phi_deg, dtype=np.float64)), jacobian)
    path = tmp_path / "aniso.bsdf"
    path.write_bytes(data)
    material = rgl.RGLMaterial.from_bytes(data, str(path))
    assert not material.is_isotropic
    assert material.reduction == round(360 / (phi_deg[-1] - phi_deg[0]))
    gen = np.random.default_rng(7)
    wi, wo = hemisphere(gen, N_PAIRS // 2), hemisphere(gen, N_PAIRS // 2)
    ours = material.eval(wi, wo)
    ref = mitsuba_brdf(path, wi, wo)
    worst, n = worst_relative(ours, ref)
    print(f"anisotropic phi_i={phi_deg} jacobian={jacobian}: worst relative error {worst:.3e} ({n} values)")
    assert n > 250
    assert worst < REL_TOL


# --- evaluation properties --------------------------------------------------------------------

def test_zero_below_horizon_and_shapes(shared_data: Path, rng: np.random.Generator) -> None:
    path = rgl_dir(shared_data) / "paper_white_rgb.bsdf"
    material = rgl.RGLMaterial.from_bytes(path.read_bytes(), str(path))
    wi, wo = hemisphere(rng, 50), hemisphere(rng, 50)
    below = wo * np.array([1.0, 1.0, -1.0])
    assert np.all(material.eval(wi, below) == 0.0)
    assert np.all(material.eval(below, wo) == 0.0)
    out = material.eval(wi, wo)
    assert out.shape == (50, 3) and out.dtype == np.float64
    assert np.all(out > 0.0)  # white paper reflects everywhere above the horizon
    # One pair at a time gives the same as the vectorised call.
    np.testing.assert_allclose(material.eval(wi[3], wo[3])[0], out[3], rtol=1e-14)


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
    wo = hemisphere(rng, 200)
    ours = rgl.RGLMaterial.from_bytes(data, path.name).eval(wi, wo)
    worst, _ = worst_relative(ours, mitsuba_brdf(path, wi, wo))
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
    wo = hemisphere(rng, 300)
    ours = rgl.RGLMaterial.from_bytes(data, path.name).eval(wi, wo)
    ref = mitsuba_brdf(path, wi, wo)
    assert np.mean(ref[:, 0] < 0) > 0.1
    np.testing.assert_allclose(ours, ref, rtol=REL_TOL, atol=REL_TOL * VALUE_FLOOR)


# --- anisotropic files written by the tabulator -----------------------------------------------

#: phi_i grids (degrees) of symmetry 1, 2 and 4, as the RGL database reduces them.
ANISO_PHI_I = {1: np.arange(-180.0, 180.1, 30.0), 2: np.arange(-180.0, 0.1, 22.5),
               4: np.arange(-180.0, -89.9, 15.0)}
ANISO_THETA_I = [0.0, 15.0, 30.0, 45.0, 60.0, 75.0]


def _aniso_file(tmp_path: Path, reduction: int) -> tuple[Path, bytes]:
    from tests.io.aniso_brdf import aniso_ggx

    data = rgl.tabulate(aniso_ggx(), ANISO_THETA_I, "anisotropic GGX", nodes=48,
                        phi_i_deg=ANISO_PHI_I[reduction])
    path = tmp_path / f"aniso{reduction}.bsdf"
    path.write_bytes(data)
    return path, data


@pytest.mark.parametrize("reduction", [1, 2, 4])
def test_tabulated_anisotropic_file_matches_mitsuba(tmp_path: Path, reduction: int) -> None:
    """An anisotropic GGX tabulated with phi_i reduced by symmetry 1, 2 or 4: Mitsuba 3's
    ``measured`` (the reference) and our evaluator agree at random direction pairs, incidences
    between the phi_i and theta_i nodes and outside the reduced phi_i range included."""
    path, data = _aniso_file(tmp_path, reduction)
    material = rgl.RGLMaterial.from_bytes(data, path.name)
    assert not material.is_isotropic and material.reduction == reduction
    gen = np.random.default_rng(14 + reduction)
    wi, wo = hemisphere(gen, N_PAIRS), hemisphere(gen, N_PAIRS)
    ours = material.eval(wi, wo)
    ref = mitsuba_brdf(path, wi, wo)
    worst, n = worst_relative(ours, ref)
    print(f"tabulated anisotropic GGX, symmetry {reduction}: worst relative error {worst:.3e} ({n} values)")
    assert n > 0.9 * ours.size  # the diffuse base keeps nearly every value above the floor
    assert worst < REL_TOL
    # Anisotropic for real: turning the pair about the normal changes the value.
    turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    turned = material.eval(wi @ turn.T, wo @ turn.T)
    both = (ours > VALUE_FLOOR) & (turned > VALUE_FLOOR)
    assert np.median(np.abs(turned[both] - ours[both]) / ours[both]) > 0.05


def test_tabulated_anisotropic_file_reproduces_its_brdf(tmp_path: Path) -> None:
    """At the file's incidences the table is the analytic BRDF up to the bilinear interpolation
    of its 48 x 48 half-vector nodes (compared up to 70 degrees, where dividing out cos(theta_o)
    does not magnify it), and the lobe follows the tangent."""
    from tests.io.aniso_brdf import aniso_ggx

    path, data = _aniso_file(tmp_path, 1)
    material = rgl.RGLMaterial.from_bytes(data, path.name)
    gen = np.random.default_rng(3)
    theta = np.radians(gen.choice(ANISO_THETA_I[1:5], 400))
    phi = np.radians(gen.choice(ANISO_PHI_I[1], 400))
    wi = spherical_to_vector(theta.astype(np.float32), phi.astype(np.float32))
    wo = hemisphere(gen, 400)
    inner = wo[:, 2] > np.cos(np.radians(70.0))
    truth = aniso_ggx()(wi, wo)
    np.testing.assert_allclose(material.eval(wi, wo)[inner], truth[inner], rtol=0.08)
    # The mirror direction of an incidence along the tangent is brighter than across it.
    along = material.eval(spherical_to_vector(0.5, 0.0), spherical_to_vector(0.5 + 0.3, np.pi))
    across = material.eval(spherical_to_vector(0.5, np.pi / 2), spherical_to_vector(0.5 + 0.3, -np.pi / 2))
    assert along[0, 0] < across[0, 0]  # alpha_x < alpha_y: narrower along x, so off-peak darker


@pytest.mark.parametrize("phi_i", [[-180.0, 0.0, 180.0][:2], [-90.0, 0.0, 90.0], [-180.0, -60.0, 60.0]])
def test_tabulate_refuses_a_phi_i_grid_mitsuba_cannot_fold(phi_i: list[float]) -> None:
    from brdfdb.errors import BrdfdbError

    with pytest.raises(BrdfdbError, match="phi_i must be"):
        rgl.tabulate(lambda wi, wo: np.ones((len(wi), 3)), [0, 30], "x", phi_i_deg=phi_i)
