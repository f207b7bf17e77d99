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
