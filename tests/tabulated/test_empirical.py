"""The empirical model reproduces its samples and interpolates an analytic BRDF it was built from."""

from __future__ import annotations

import numpy as np
import pytest

from brdfdb.errors import BrdfdbError
from brdfdb.geometry import directions_to_angles, normalize, spherical_to_vector
from brdfdb.grids import merl_directions
from brdfdb.measurement import Channels, Measurement, SourceInfo
from brdfdb.models.blinn1977 import VARIANTS as BLINN_VARIANTS
from brdfdb.models.lambert1760 import Lambert
from brdfdb.tabulated.empirical import Empirical


def measurement_from(model, params, wi, wo, grid="scattered") -> Measurement:
    values = model.eval(params, wi, wo)
    return Measurement(name="m", angles=directions_to_angles(wi, wo), values=values,
                       valid=np.ones_like(values, bool), channels=Channels.rgb(),
                       source=SourceInfo("m", "test"), grid=grid)


def random_upper(rng, n):
    return normalize(rng.normal(size=(n, 3)) * [1, 1, 0] + [0, 0, 1] * rng.uniform(0.1, 1, (n, 1)))


def test_scattered_reproduces_its_samples(rng):
    wi, wo = random_upper(rng, 400), random_upper(rng, 400)
    blinn = BLINN_VARIANTS[0]()
    params = {"kd": [0.2, 0.3, 0.4], "ks": [0.5, 0.5, 0.5], "n": 20.0}
    m = measurement_from(blinn, params, wi, wo)
    np.testing.assert_allclose(Empirical(m).eval({}, wi, wo), m.values, rtol=1e-12)


def test_lambertian_data_interpolates_exactly(rng):
    """A constant BRDF stays constant under any convex interpolation."""
    wi, wo = random_upper(rng, 300), random_upper(rng, 300)
    m = measurement_from(Lambert(), {"kd": [0.3, 0.5, 0.7]}, wi, wo)
    out = Empirical(m).eval({}, random_upper(rng, 100), random_upper(rng, 100))
    np.testing.assert_allclose(out, np.broadcast_to(np.array([0.3, 0.5, 0.7]) / np.pi, out.shape), rtol=1e-12)


def test_merl_grid_trilinear_is_close_to_the_model(rng):
    wi, wo = merl_directions()
    blinn = BLINN_VARIANTS[0]()
    params = {"kd": [0.2, 0.2, 0.2], "ks": [0.3, 0.3, 0.3], "n": 10.0}
    m = measurement_from(blinn, params, wi, wo, grid="merl")
    theta = rng.uniform(0.1, 1.2, (2, 500))
    qi = spherical_to_vector(theta[0], np.zeros(500))
    qo = spherical_to_vector(theta[1], rng.uniform(-np.pi, np.pi, 500))
    expect = blinn.eval(params, qi, qo)
    got = Empirical(m).eval({}, qi, qo)
    assert np.all(np.isfinite(got)) and np.all(got >= 0)
    np.testing.assert_allclose(got, expect, rtol=0.02)  # a smooth lobe on a 1-degree grid


def test_masked_samples_never_contribute(rng):
    wi, wo = random_upper(rng, 200), random_upper(rng, 200)
    m = measurement_from(Lambert(), {"kd": [0.5, 0.5, 0.5]}, wi, wo)
    m.values[::2] = 1e6  # garbage in masked entries must not leak
    m.valid[::2] = False
    out = Empirical(m).eval({}, random_upper(rng, 50), random_upper(rng, 50))
    np.testing.assert_allclose(out, np.full(out.shape, 0.5 / np.pi), rtol=1e-12)


def test_below_horizon_is_zero_and_unbound_model_errors(rng):
    wi, wo = random_upper(rng, 50), random_upper(rng, 50)
    m = measurement_from(Lambert(), {"kd": [0.5, 0.5, 0.5]}, wi, wo)
    below = wo * [1, 1, -1]
    assert (Empirical(m).eval({}, wi, below) == 0).all()
    with pytest.raises(BrdfdbError):
        Empirical().eval({}, wi, wo)


def test_rgl_source_is_evaluated_exactly(shared_data, rng):
    """With its source bytes, an RGL measurement evaluates through the file itself, off the grid."""
    from brdfdb.io import read_measurement, source_table
    from brdfdb.io.rgl import RGLMaterial

    path = shared_data / "rgl_epfl" / "paper_white_rgb.bsdf"
    m = read_measurement(path)
    wi, wo = random_upper(rng, 200), random_upper(rng, 200)
    expect = RGLMaterial.from_bytes(path.read_bytes(), path.name).eval(wi, wo)
    table = source_table("rgl", m.source.data, path.name)
    np.testing.assert_array_equal(Empirical.from_measurement(m, table).eval({}, wi, wo), expect)
    assert source_table("merl", b"", "x.binary") is None  # MERL files are tables of values only


def test_anisotropic_scattered_data_keeps_phi_i(rng):
    """An anisotropic measurement is interpolated in 4D: each sample reproduced exactly, and a
    pair turned about the normal reads the other samples, not the same ones (as a 3D embedding
    of phi_o - phi_i would)."""
    from tests.io.aniso_brdf import aniso_ggx

    wi, wo = random_upper(rng, 600), random_upper(rng, 600)
    f = aniso_ggx()
    values = f(wi, wo)
    m = Measurement(name="m", angles=directions_to_angles(wi, wo), values=values,
                    valid=np.ones_like(values, bool), channels=Channels.rgb(),
                    source=SourceInfo("m", "test"), isotropic=False, isotropy_basis="values")
    emp = Empirical.from_measurement(m)
    np.testing.assert_allclose(emp.eval({}, wi[:50], wo[:50]), values[:50], rtol=1e-12)
    iso = Empirical.from_measurement(Measurement(name="m", angles=m.angles, values=values, valid=m.valid,
                                                 channels=Channels.rgb(), source=SourceInfo("m", "test")))
    turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    twi, two = wi[:50] @ turn.T, wo[:50] @ turn.T
    assert np.allclose(iso.eval({}, twi, two), values[:50], rtol=1e-12)  # 3D: blind to the turn
    assert not np.allclose(emp.eval({}, twi, two), values[:50], rtol=0.05)


def test_utia_grid_is_interpolated_quadrilinearly():
    from brdfdb.io import utia
    from tests.io.aniso_brdf import aniso_ggx

    m = utia.read(utia.tabulate(aniso_ggx()), "x.bin")
    emp = Empirical.from_measurement(m)
    wi = spherical_to_vector(np.radians([37.0, 20.0]), np.radians([100.0, 10.0]))
    wo = spherical_to_vector(np.radians([50.0, 33.0]), np.radians([-80.0, 190.0]))
    expect = utia.UTIATable(m.values, m.valid).eval(wi, wo)
    np.testing.assert_array_equal(emp.eval({}, wi, wo), expect)
    assert np.all(expect > 0)
