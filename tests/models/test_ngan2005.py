"""Two-lobe microfacet model (ngan2005): one-lobe limit, lobe symmetry, energy, reciprocity.

References: the one-lobe limit is the walter2007 model of the same D, G and Schlick F, which
tests/models/test_mitsuba_crosscheck.py checks against Mitsuba 3; energy by cosine-weighted
Monte Carlo (albedo <= ks1 + ks2 = 1 with F = 1, from the normalised D of each lobe). The 50-digit
mpmath reference at grazing/degenerate directions and every parameter bound runs in
tests/stability. The last test fits synthetic two-lobe data (the fitter's three linear parameters).
"""

from __future__ import annotations

import numpy as np
import pytest

from brdfdb.fit import FitOptions, fit
from brdfdb.fit.synthetic import synthetic_measurement
from brdfdb.geometry import spherical_to_vector
from brdfdb.measurement import Channels
from brdfdb.models import get_model
from brdfdb.models.ngan2005 import VARIANTS
from tests.directions import random_directions

KEYS = [cls().key for cls in VARIANTS]
P = {"kd": [0.05, 0.1, 0.2], "ks1": [0.6, 0.5, 0.4], "ks2": [0.3, 0.2, 0.1], "m1": 0.03, "m2": 0.3,
     "F0": [0.9, 0.04, 0.5]}


@pytest.mark.parametrize("key", KEYS)
def test_reciprocity(key: str, physics, rng) -> None:
    physics.assert_reciprocal(get_model(key), P, rng)


@pytest.mark.parametrize("key", KEYS)
def test_shapes_agree(key: str, physics, rng) -> None:
    physics.assert_shapes_agree(get_model(key), P, rng, channels=3)


@pytest.mark.parametrize("key", KEYS)
def test_one_lobe_is_walter2007_and_lobes_add(key: str, physics, rng) -> None:
    wi, wo = physics.hemisphere(rng, 2000), physics.hemisphere(rng, 2000)
    walter = get_model(key.replace("ngan2005", "walter2007"))
    two = get_model(key).eval(P, wi, wo)
    common = {"F0": P["F0"]}
    first = walter.eval(common | {"kd": P["kd"], "ks": P["ks1"], "m": P["m1"]}, wi, wo)
    second = walter.eval(common | {"kd": 0.0, "ks": P["ks2"], "m": P["m2"]}, wi, wo)
    np.testing.assert_allclose(two, first + second, rtol=1e-12, atol=1e-300)
    swapped = P | {"ks1": P["ks2"], "ks2": P["ks1"], "m1": P["m2"], "m2": P["m1"]}
    np.testing.assert_allclose(get_model(key).eval(swapped, wi, wo), two, rtol=1e-12, atol=1e-300)


@pytest.mark.parametrize("key", KEYS)
def test_energy_bounded_by_the_lobe_weights(key: str, physics, rng) -> None:
    p = {"kd": 0.0, "ks1": 0.5, "ks2": 0.5, "m1": 0.2, "m2": 0.6, "F0": 1.0}
    for theta in (0.0, 0.8, 1.4):
        mean, err = physics.directional_albedo(get_model(key), p, spherical_to_vector(theta, 0.3), rng)
        assert mean[0] <= 1.0 + 4 * err[0], (theta, mean, err)


def test_fit_separates_the_two_lobes() -> None:
    """Synthetic two-lobe data (additive noise 1e-3 on f cos theta_i, 600 pairs, one channel):
    both roughnesses come back within 5% (as the sharp/broad pair in either order)."""
    rng = np.random.default_rng(11)
    model = get_model("ngan2005:ggx_schlick")
    truth = {"kd": [0.1], "ks1": [0.4], "ks2": [0.3], "m1": 0.04, "m2": 0.35, "F0": [0.05]}
    wi, wo = random_directions(600, rng)
    m = synthetic_measurement(model, truth, wi, wo, 1e-3, rng, channels=Channels(names=("v",)))
    r = fit(m, model, FitOptions(uncertainty=False, seed=0))
    found = sorted([r.params["m1"], r.params["m2"]])
    np.testing.assert_allclose(found, [0.04, 0.35], rtol=0.05)
