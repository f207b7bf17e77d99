"""Lafortune 1997 generalised cosine lobes: Phong as a special case, retro-reflection, reciprocity.

References: Lafortune et al., SIGGRAPH 1997, Sec. 3 (-C_x = C_z is Phong's lobe); the Phong
comparison uses phong1975 (itself checked against its paper form and mpmath); the other values
are hand-derived. The 50-digit mpmath reference at grazing/degenerate directions and every
parameter bound runs in tests/stability.
"""

from __future__ import annotations

import numpy as np
import pytest

from brdfdb.geometry import spherical_to_vector
from brdfdb.models import get_model

ONE = {"kd": [0.1, 0.2, 0.3], "ks": [5.0, 2.0, 1.0], "psi": 2.5, "n": 20.0}
TWO = {"kd": [0.1, 0.2, 0.3], "ks1": [5.0, 2.0, 1.0], "psi1": 2.5, "n1": 20.0, "ks2": [0.5, 0.4, 0.3],
       "psi2": 0.6, "n2": 3.0}


@pytest.mark.parametrize(("key", "p"), [("lafortune1997:one_lobe", ONE), ("lafortune1997:two_lobes", TWO)])
def test_reciprocity_and_shapes(key: str, p: dict, physics, rng) -> None:
    physics.assert_reciprocal(get_model(key), p, rng)
    physics.assert_shapes_agree(get_model(key), p, rng, channels=3)


@pytest.mark.parametrize("n", [1.0, 50.0, 800.0])
def test_three_quarter_pi_is_phong(n: float, physics, rng) -> None:
    """psi = 3 pi/4: the bracket is (R.V) / sqrt(2), so ks 2^(n/2) gives Phong's classic ks."""
    wi, wo = physics.hemisphere(rng, 3000), physics.hemisphere(rng, 3000)
    phong = get_model("phong1975:classic").eval({"kd": ONE["kd"], "ks": ONE["ks"], "n": n}, wi, wo)
    laf = get_model("lafortune1997:one_lobe").eval(
        {"kd": ONE["kd"], "ks": np.array(ONE["ks"]) * 2 ** (n / 2), "psi": 0.75 * np.pi, "n": n}, wi, wo)
    np.testing.assert_allclose(laf, phong, rtol=1e-9 * max(n, 1.0), atol=1e-300)


def test_two_lobes_are_the_sum_of_one_lobe_fits(physics, rng) -> None:
    wi, wo = physics.hemisphere(rng, 2000), physics.hemisphere(rng, 2000)
    one = get_model("lafortune1997:one_lobe")
    first = one.eval({"kd": TWO["kd"], "ks": TWO["ks1"], "psi": TWO["psi1"], "n": TWO["n1"]}, wi, wo)
    second = one.eval({"kd": 0.0, "ks": TWO["ks2"], "psi": TWO["psi2"], "n": TWO["n2"]}, wi, wo)
    np.testing.assert_allclose(get_model("lafortune1997:two_lobes").eval(TWO, wi, wo), first + second,
                               rtol=1e-13, atol=1e-300)


def test_retro_lobe_peaks_toward_the_light() -> None:
    """psi < pi/2 (C_xy > 0): at theta_i = 60 deg the lobe is larger back toward the light than in
    the mirror direction; psi = 3 pi/4 the other way round."""
    model = get_model("lafortune1997:one_lobe")
    wi = spherical_to_vector(np.radians(60), 0.0)
    back, mirror = wi, spherical_to_vector(np.radians(60), np.pi)
    retro = {"kd": 0.0, "ks": 1.0, "psi": 0.4, "n": 10.0}
    assert model.eval(retro, wi, back)[0] > 10 * model.eval(retro, wi, mirror)[0]
    spec = retro | {"psi": 0.75 * np.pi}
    assert model.eval(spec, wi, mirror)[0] > 10 * model.eval(spec, wi, back)[0]


def test_n_zero_is_constant_above_the_horizon(physics, rng) -> None:
    wi, wo = physics.hemisphere(rng, 500), physics.hemisphere(rng, 500)
    f = get_model("lafortune1997:one_lobe").eval({"kd": 0.0, "ks": 2.0, "psi": 2.0, "n": 0.0}, wi, wo)
    np.testing.assert_array_equal(f, 2.0)
