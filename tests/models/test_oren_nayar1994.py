"""Oren-Nayar 1994 qualitative model: analytic cases, reciprocity, the Lambert limit.

References: Oren & Nayar, SIGGRAPH 1994, eq. (30); the values below are hand-derived from it
(A, B written out here, not taken from the module). The 50-digit mpmath reference (with the
angles themselves) at grazing/degenerate directions and every parameter bound runs in
tests/stability. No energy test: the qualitative model promises no albedo bound.
"""

from __future__ import annotations

import numpy as np
import pytest

from brdfdb.geometry import spherical_to_vector
from brdfdb.models import get_model

P = {"kd": [0.2, 0.5, 0.8], "sigma": 0.4}


def _ab(sigma: float) -> tuple[float, float]:
    return 1 - 0.5 * sigma**2 / (sigma**2 + 0.33), 0.45 * sigma**2 / (sigma**2 + 0.09)


def test_reciprocity(physics, rng) -> None:
    physics.assert_reciprocal(get_model("oren-nayar"), P, rng)


def test_shapes_agree(physics, rng) -> None:
    physics.assert_shapes_agree(get_model("oren-nayar"), P, rng, channels=3)


def test_sigma_zero_is_lambert(physics, rng) -> None:
    wi, wo = physics.hemisphere(rng, 500), physics.hemisphere(rng, 500)
    f = get_model("oren-nayar").eval(P | {"sigma": 0.0}, wi, wo)
    np.testing.assert_allclose(f, np.broadcast_to(np.array(P["kd"]) / np.pi, f.shape), rtol=1e-15)


@pytest.mark.parametrize(("ti", "to", "dphi", "term"), [
    (60, 60, 0, np.sin(np.radians(60)) * np.tan(np.radians(60))),  # back-scatter: 1.5
    (60, 60, 180, 0.0),  # forward, in plane: the B term vanishes
    (30, 70, 45, np.cos(np.radians(45)) * np.sin(np.radians(70)) * np.tan(np.radians(30))),
    (0, 50, 0, 0.0),  # at the normal tan(beta) = 0
])
def test_hand_values(ti: float, to: float, dphi: float, term: float) -> None:
    a, b = _ab(0.4)
    wi = spherical_to_vector(np.radians(ti), 0.3)
    wo = spherical_to_vector(np.radians(to), 0.3 + np.radians(dphi))
    f = get_model("oren-nayar").eval(P, wi, wo)
    np.testing.assert_allclose(f, np.array(P["kd"]) / np.pi * (a + b * term), rtol=1e-12)


def test_retro_reflection_brightens_with_roughness() -> None:
    """The signature of rough diffusers: at theta_i = theta_o = 70 deg the back-scatter direction is
    brighter than Lambert and grows with sigma."""
    w = spherical_to_vector(np.radians(70), 0.0)
    values = [get_model("oren-nayar").eval({"kd": 1.0, "sigma": s}, w, w)[0] for s in (0.0, 0.3, 0.6)]
    assert values[0] < values[1] < values[2]
