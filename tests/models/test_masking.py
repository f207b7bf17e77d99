"""Microfacet masking G: Smith G1 forms and GGX Lambda against mpmath, limits, the V-groove G.

References: Walter et al. 2007 eq. (25), (27), (34); Heitz 2014 eq. (72) (G1 = 1 / (1 + Lambda));
Cook & Torrance 1982 (V-groove G). 50-digit mpmath references; limits hand-derived.
"""

from __future__ import annotations

import mpmath
import numpy as np
import pytest
from scipy import special

from brdfdb.geometry import spherical_to_vector
from brdfdb.models.masking import (
    ggx_lambda,
    smith_g1_beckmann,
    smith_g1_beckmann_rational,
    smith_g1_ggx,
)
from brdfdb.models.microfacet import MicrofacetGeometry
from brdfdb.models.reference import (
    smith_g1_beckmann_mp,
    smith_g1_beckmann_rational_mp,
    smith_g1_ggx_mp,
)

G1_CASES = [("beckmann", smith_g1_beckmann, smith_g1_beckmann_mp),
            ("beckmann_rational", smith_g1_beckmann_rational, smith_g1_beckmann_rational_mp)]


@pytest.mark.parametrize(("name", "g1", "g1_mp"), G1_CASES)
def test_beckmann_g1_against_mpmath(name: str, g1, g1_mp) -> None:
    """The Beckmann G1 take cot(theta); the references take tan^2(theta)."""
    theta = np.radians([1e-6, 1.0, 20.0, 45.0, 70.0, 85.0, 89.9, 89.99999])
    cot = 1 / np.tan(theta)
    with mpmath.workdps(50):
        for m in (1e-4, 0.05, 0.5, 1.0):
            for c, v in zip(cot, g1(cot, m), strict=True):
                ref = g1_mp(1 / mpmath.mpf(float(c)) ** 2, m)
                assert abs(v - ref) / ref <= 1e-12, (name, m, c)


def test_ggx_g1_against_mpmath() -> None:
    tan2 = np.tan(np.radians([0.0, 1.0, 45.0, 85.0, 89.99999])) ** 2
    with mpmath.workdps(50):
        for m in (1e-4, 0.05, 1.0):
            for t, v in zip(tan2, smith_g1_ggx(tan2, m), strict=True):
                ref = smith_g1_ggx_mp(mpmath.mpf(float(t)), m)
                assert abs(v - ref) / ref <= 1e-13


def test_g1_limits() -> None:
    """1 at the normal (cot = inf, tan = 0); -> 0 at grazing; in (0, 1]."""
    assert smith_g1_beckmann(np.inf, 0.3) == 1.0
    assert smith_g1_beckmann_rational(np.inf, 0.3) == 1.0
    assert smith_g1_ggx(0.0, 0.3) == 1.0
    assert smith_g1_beckmann(1e-12, 0.3) < 1e-10
    assert smith_g1_beckmann_rational(1e-12, 0.3) < 1e-10
    assert smith_g1_ggx(1e24, 0.3) < 1e-10
    cot = np.geomspace(1e-6, 1e3, 1000)
    for g in (smith_g1_beckmann(cot, 0.2), smith_g1_ggx(1 / cot**2, 0.2)):
        assert np.all((g > 0) & (g <= 1 + 1e-15)) and np.all(np.diff(g) >= -1e-15)  # monotone in cot
    # Walter's rational fit overshoots 1 just below its cut-off (at most 1.0000613, near a = 1.589), then
    # drops to exactly 1; Mitsuba inherits this. Bounded, so F D G stays finite and >= 0.
    rational = smith_g1_beckmann_rational(cot, 0.2)
    assert np.all(rational > 0) and 1.00005 < rational.max() < 1.0000614


def test_rational_g1_differs_from_exact_by_measured_amount() -> None:
    """Walter 2007 claims < 0.35 % for eq. (27); measured: 0.313 % in G1 (near a = 1.34) and
    0.626 % in the product G1(i) G1(o) — the difference TOOLCHAIN.md reports against Mitsuba."""
    a = np.geomspace(1e-4, 10, 200_001)
    rel = smith_g1_beckmann_rational(a, 1.0) / smith_g1_beckmann(a, 1.0) - 1
    assert 0.0030 < np.max(np.abs(rel)) < 0.0035
    a_i, a_o = np.meshgrid(np.geomspace(1e-3, 5, 800), np.geomspace(1e-3, 5, 800))
    prod = (smith_g1_beckmann_rational(a_i, 1.0) * smith_g1_beckmann_rational(a_o, 1.0)
            / (smith_g1_beckmann(a_i, 1.0) * smith_g1_beckmann(a_o, 1.0)) - 1)
    assert 0.0060 < np.max(np.abs(prod)) < 0.0065
    assert np.all(rel[a >= 1.6] >= -1e-15)  # beyond the cut-off the approximation is 1 >= exact


def _vgroove_g(wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """The models' V-groove G (MicrofacetGeometry.vgroove_cc holds G / (cos_i cos_o))."""
    g = MicrofacetGeometry(wi, wo)
    return g.vgroove_cc * g.cos_i * g.cos_o


def test_vgroove_g() -> None:
    """Hand values: normal pair gives 1; grazing light gives 2 NH NL / VH; G symmetric in L, V;
    below the horizon 0."""
    up = np.array([[0.0, 0.0, 1.0]])
    assert _vgroove_g(up, up)[0] == 1.0
    wi, wo = spherical_to_vector(np.radians(85.0), 0.0), spherical_to_vector(np.radians(10.0), np.pi)
    h = (wi + wo) / np.linalg.norm(wi + wo)
    expected = min(1.0, 2 * h[2] * wo[2] / (wi @ h), 2 * h[2] * wi[2] / (wi @ h))
    assert expected < 1.0
    assert _vgroove_g(wi[None], wo[None])[0] == pytest.approx(expected, rel=1e-14)
    assert _vgroove_g(wo[None], wi[None])[0] == pytest.approx(expected, rel=1e-14)
    below = spherical_to_vector(np.radians(100.0), 0.0)
    assert _vgroove_g(below[None], wo[None])[0] == 0.0


def test_exact_g1_cutoff_is_exact() -> None:
    """Above a = 6 the closed form itself rounds to 1, so skipping it there changes nothing; the
    subset path (few directions below the cut-off) and the full path agree bit for bit."""
    a = np.linspace(6.0, 40.0, 1000)
    with np.errstate(under="ignore"):
        direct = 2.0 / (1.0 + special.erf(a) + np.exp(-a * a) / (np.sqrt(np.pi) * a))
    assert np.all(direct == 1.0)
    cot = np.concatenate([np.geomspace(1e-3, 2.0, 50), np.full(1000, 50.0)])
    for g1 in (smith_g1_beckmann, smith_g1_beckmann_rational):
        few = g1(cot, 0.3)  # 50 of 1050 below the cut-off: subset path
        many = g1(cot[:50], 0.3)  # all below: full path
        np.testing.assert_array_equal(few[:50], many)
        assert np.all(few[50:] == 1.0)


def test_ggx_lambda_is_the_g1_identity() -> None:
    """G1 = 1 / (1 + Lambda) (Heitz 2014 eq. 72), and Lambda = (sqrt(1 + m^2 tan^2) - 1) / 2 in mpmath,
    to rounding of 1 + Lambda (the form cancels near the normal, where Lambda -> 0 and G1 -> 1)."""
    tan2 = np.array([0.0, 1e-12, 1e-4, 0.3, 1.0, 57.0, 1e8])
    for m in (1e-4, 0.1, 0.5, 1.0):
        lam = ggx_lambda(tan2, m)
        np.testing.assert_allclose(smith_g1_ggx(tan2, m), 1.0 / (1.0 + lam), rtol=1e-15)
        with mpmath.workdps(50):
            for t, v in zip(tan2, lam, strict=True):
                ref = (mpmath.sqrt(1 + mpmath.mpf(m) ** 2 * mpmath.mpf(float(t))) - 1) / 2
                assert abs(v - ref) <= 1e-15 * (1 + ref)
