"""Lambert 1760: f = kd/pi, albedo kd, reciprocity, shapes, frozen values."""

from __future__ import annotations

import mpmath
import numpy as np
import pytest

from brdfdb.geometry import spherical_to_vector
from brdfdb.models import get_model

KD = np.array([0.05, 0.4, 0.9])


def test_value_is_kd_over_pi(physics, rng) -> None:
    m = get_model("lambert1760")
    wi, wo = physics.hemisphere(rng, 1000), physics.hemisphere(rng, 1000)
    np.testing.assert_allclose(m.eval({"kd": KD}, wi, wo), np.broadcast_to(KD / np.pi, (1000, 3)), rtol=1e-15)


def test_zero_below_horizon() -> None:
    wi = spherical_to_vector(np.radians([30.0, 90.0, 120.0, 180.0]), 0.0)
    f = get_model("lambert1760").eval({"kd": KD}, wi, [0.0, 0.0, 1.0])
    assert np.all(f[0] > 0) and np.all(f[1:] == 0.0)


@pytest.mark.parametrize("theta_i", [0.0, 40.0, 85.0])
def test_albedo_is_kd(theta_i: float, physics, rng) -> None:
    """int kd/pi cos(theta_o) dw_o = kd at every incidence (Monte Carlo: every sample is exactly kd)."""
    wi = spherical_to_vector(np.radians(theta_i), 0.0)
    mean, err = physics.directional_albedo(get_model("lambert1760"), {"kd": KD}, wi, rng)
    assert np.all(np.abs(mean - KD) <= 4 * err + 1e-10 * KD)  # 1e-10: rounding of the 200k-term mean


def test_reciprocity(physics, rng) -> None:
    physics.assert_reciprocal(get_model("lambert1760"), {"kd": KD}, rng)


def test_shapes_agree(physics, rng) -> None:
    physics.assert_shapes_agree(get_model("lambert1760"), {"kd": KD}, rng, 3)
    physics.assert_shapes_agree(get_model("lambert1760"), {"kd": 0.3}, rng, 1)


def test_lobe_is_the_kd_basis() -> None:
    m = get_model("lambert1760")
    geom = m.prepare(spherical_to_vector([0.1, 2.0], 0.0), [0.0, 0.0, 1.0])
    basis = m.lobes({"kd": KD}, geom)
    assert set(basis) == {"kd"} and basis["kd"].shape == (2, 1)
    assert basis["kd"][0, 0] == 1 / np.pi and basis["kd"][1, 0] == 0.0


def test_frozen_angle_sweep(physics) -> None:
    """kd/pi in 50 digits above the horizon, 0 below, at the shared 20-angle sweep."""
    def regenerate() -> list[list[str]]:
        with mpmath.workdps(50):
            return [[mpmath.nstr(mpmath.mpf(kd) / mpmath.pi if ti < 90 and to < 90 else 0, 17) for kd in KD]
                    for ti, to, _ in physics.angle_sweep_deg]
    frozen = [FROZEN_ABOVE] * 19 + [(0, 0, 0)]
    wi, wo = physics.sweep_directions()
    physics.check_frozen(get_model("lambert1760").eval({"kd": KD}, wi, wo), frozen, regenerate)


#: 0.05/pi, 0.4/pi, 0.9/pi to 17 digits (mpmath, 50 digits).
FROZEN_ABOVE = (0.015915494309189534, 0.12732395447351628, 0.28647889756541161)
