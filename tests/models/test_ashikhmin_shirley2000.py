"""Ashikhmin-Shirley 2000: a hand value, symmetries, energy, reciprocity.

References: Ashikhmin & Shirley, JGT 5(2) 2000, eq. (4) and (5), the normal-incidence value
hand-derived from them; energy by cosine-weighted Monte Carlo (albedo <= 1 for Rd, Rs <= 1, the
model's design). The 50-digit mpmath reference (normalised half vector and its azimuth) at
grazing/degenerate directions and every parameter bound runs in tests/stability.
"""

from __future__ import annotations

import numpy as np
import pytest

from brdfdb.geometry import spherical_to_vector
from brdfdb.models import get_model

ISO = {"Rd": [0.2, 0.5, 0.8], "Rs": [0.05, 0.5, 0.9], "n": 80.0}
ANISO = {"Rd": [0.2, 0.5, 0.8], "Rs": [0.05, 0.5, 0.9], "n_u": 20.0, "n_v": 500.0, "rotation": 0.9}
Z = np.array([0.0, 0.0, 1.0])


@pytest.mark.parametrize(("key", "p"), [("ashikhmin_shirley2000:isotropic", ISO),
                                        ("ashikhmin_shirley2000:anisotropic", ANISO)])
def test_reciprocity_and_shapes(key: str, p: dict, physics, rng) -> None:
    physics.assert_reciprocal(get_model(key), p, rng)
    physics.assert_shapes_agree(get_model(key), p, rng, channels=3)


def test_normal_incidence() -> None:
    """wi = wo = +z: lobe 1, k.h = 1, F = Rs; diffuse 28/(23 pi) Rd (1 - Rs) (31/32)^2."""
    f = get_model("ashikhmin_shirley2000:anisotropic").eval(ANISO, Z, Z)
    rd, rs = np.array(ANISO["Rd"]), np.array(ANISO["Rs"])
    spec = np.sqrt(21.0 * 501.0) / (8 * np.pi) * rs
    diff = 28 / (23 * np.pi) * rd * (1 - rs) * (31 / 32) ** 2
    np.testing.assert_allclose(f, spec + diff, rtol=1e-13)


def test_isotropic_equals_equal_exponents_and_rotation_symmetry(physics, rng) -> None:
    wi, wo = physics.hemisphere(rng, 2000), physics.hemisphere(rng, 2000)
    aniso = get_model("ashikhmin_shirley2000:anisotropic")
    iso = get_model("ashikhmin_shirley2000:isotropic").eval(ISO, wi, wo)
    same = aniso.eval({"Rd": ISO["Rd"], "Rs": ISO["Rs"], "n_u": 80.0, "n_v": 80.0, "rotation": 2.0}, wi, wo)
    np.testing.assert_allclose(same, iso, rtol=1e-12)
    base = aniso.eval(ANISO, wi, wo)
    swapped = ANISO | {"n_u": 500.0, "n_v": 20.0, "rotation": 0.9 + np.pi / 2}
    np.testing.assert_allclose(aniso.eval(swapped, wi, wo), base, rtol=1e-9)
    assert np.max(np.abs(aniso.eval(ANISO | {"rotation": 0.0}, wi, wo) - base)) > 0.1 * base.max()


@pytest.mark.parametrize(("nu", "nv"), [(0.0, 0.0), (1.0, 1.0), (10.0, 1000.0), (100.0, 100.0)])
def test_albedo_at_most_one(nu: float, nv: float, physics, rng) -> None:
    model = get_model("ashikhmin_shirley2000:anisotropic")
    for rd, rs in ((0.0, 1.0), (1.0, 0.0), (1.0, 0.05)):
        p = {"Rd": rd, "Rs": rs, "n_u": nu, "n_v": nv, "rotation": 0.3}
        for theta in (0.0, 0.8, 1.3, 1.55):
            mean, err = physics.directional_albedo(model, p, spherical_to_vector(theta, 0.5), rng, n=200_000)
            assert mean[0] <= 1.0 + 4 * err[0], (p, theta, mean, err)
