"""Microfacet D and G: normalisation by quadrature, limits, mpmath references, cached geometry.

References: Walter et al. 2007 eq. (4) (int D cos d omega = 1), (25), (27), (33), (34);
Cook & Torrance 1982 (Gaussian D, V-groove G). Integrals by scipy quadrature and 50-digit
mpmath; closed forms hand-derived in the docstrings.
"""

from __future__ import annotations

import itertools

import mpmath
import numpy as np
import pytest
from scipy import integrate, special

from brdfdb.geometry import spherical_to_vector
from brdfdb.models.microfacet import (
    DISTRIBUTIONS,
    MicrofacetGeometry,
    MpGeometry,
    UniqueLut,
    beckmann_d,
    beckmann_d_mp,
    gaussian_integral,
    gaussian_norm,
    gaussian_norm_mp,
    smith_g1_beckmann,
    smith_g1_beckmann_mp,
    smith_g1_beckmann_rational,
    smith_g1_beckmann_rational_mp,
    smith_g1_ggx,
    smith_g1_ggx_mp,
    vgroove_g,
)

ROUGHNESS = [0.01, 0.05, 0.2, 0.5, 1.0]


def _projected_integral(d: str, m: float) -> float:
    """2 pi int_0^{pi/2} D(theta) cos sin d theta, split at multiples of m for the sharp peak."""
    knots = sorted({0.0, *(k * m for k in (1, 3, 8) if k * m < np.pi / 2), np.pi / 2})

    def integrand(t: float) -> float:
        return float(DISTRIBUTIONS[d](np.tan(t) ** 2, m)) * np.cos(t) * np.sin(t)

    total = sum(integrate.quad(integrand, a, b, epsabs=0, epsrel=1e-12, limit=200)[0]
                for a, b in itertools.pairwise(knots))
    return 2 * np.pi * total


@pytest.mark.parametrize("dist", ["beckmann", "ggx", "gaussian"])
@pytest.mark.parametrize("m", ROUGHNESS)
def test_distributions_are_normalised(dist: str, m: float) -> None:
    """int D cos(theta_h) d omega = 1 (Walter 2007 eq. 4), by quadrature."""
    assert _projected_integral(dist, m) == pytest.approx(1.0, rel=1e-9)


@pytest.mark.parametrize("m", [1e-4, 1e-3, 0.01, 0.1, 0.3, 0.7, 1.0])
def test_gaussian_closed_form_against_mpmath_quadrature(m: float) -> None:
    """The Dawson/Faddeeva closed form of I(m) against 50-digit tanh-sinh quadrature."""
    with mpmath.workdps(50):
        ref = 1 / (mpmath.pi * gaussian_norm_mp(m))
        assert abs(gaussian_integral(m) - ref) / ref <= 1e-12
        assert abs(gaussian_norm(m) - gaussian_norm_mp(m)) / gaussian_norm_mp(m) <= 1e-12


def test_gaussian_tends_to_beckmann_for_smooth_surfaces() -> None:
    """Small m: c -> 1/(pi m^2) (theta ~ tan theta), the Beckmann peak value."""
    for m in (1e-4, 1e-3):
        assert gaussian_norm(m) * np.pi * m * m == pytest.approx(1.0, rel=1e-5)


def test_peak_values_and_underflow() -> None:
    """D(0) = 1/(pi m^2) for Beckmann and GGX; far from the peak Beckmann underflows to exactly 0."""
    for m in (1e-4, 0.1, 1.0):
        assert beckmann_d(0.0, m) == pytest.approx(1 / (np.pi * m * m), rel=1e-15)
        assert DISTRIBUTIONS["ggx"](0.0, m) == pytest.approx(1 / (np.pi * m * m), rel=1e-15)
    assert beckmann_d(1.0, 1e-4) == 0.0
    assert np.isfinite(beckmann_d(1e24, 1e-4))
    assert DISTRIBUTIONS["ggx"](1e24, 0.5) == pytest.approx(0.25 / np.pi, rel=1e-12)  # m^2/pi tail


def test_distributions_against_mpmath() -> None:
    tan2 = np.array([0.0, 1e-10, 1e-6, 1e-3, 0.1, 1.0, 30.0, 1e6])
    with mpmath.workdps(50):
        for m in (1e-4, 0.01, 0.3, 1.0):
            for t, v in zip(tan2, beckmann_d(tan2, m), strict=True):
                ref = beckmann_d_mp(mpmath.mpf(float(t)), m)
                if ref > 1e-300:
                    assert abs(v - ref) / ref <= 1e-12
                else:
                    assert v == 0.0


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


def test_vgroove_g() -> None:
    """Hand values: normal pair gives 1; grazing light gives 2 NH NL / VH; G symmetric in L, V."""
    assert vgroove_g(1.0, 1.0, 1.0, 1.0) == 1.0
    wi, wo = spherical_to_vector(np.radians(85.0), 0.0), spherical_to_vector(np.radians(10.0), np.pi)
    h = (wi + wo) / np.linalg.norm(wi + wo)
    expected = min(1.0, 2 * h[2] * wo[2] / (wi @ h), 2 * h[2] * wi[2] / (wi @ h))
    assert expected < 1.0
    assert vgroove_g(h[2], wi[2], wo[2], wi @ h) == pytest.approx(expected, rel=1e-15)
    assert vgroove_g(h[2], wo[2], wi[2], wo @ h) == pytest.approx(expected, rel=1e-14)
    assert vgroove_g(0.5, 0.5, 0.5, 0.0) == 0.0


def test_geometry_caches_agree_with_direct_formulas(physics, rng) -> None:
    wi, wo = physics.hemisphere(rng, 2000), physics.hemisphere(rng, 2000)
    g = MicrofacetGeometry(wi, wo)
    h = (wi + wo) / np.linalg.norm(wi + wo, axis=1, keepdims=True)
    np.testing.assert_allclose(g.tan2_h, (1 - h[:, 2] ** 2) / h[:, 2] ** 2, rtol=1e-9)
    np.testing.assert_allclose(g.cot_i, wi[:, 2] / np.hypot(wi[:, 0], wi[:, 1]), rtol=1e-14)
    np.testing.assert_allclose(g.one_minus_cos_d, 1 - np.einsum("ij,ij->i", wi, h), rtol=1e-8, atol=1e-15)
    vg = vgroove_g(h[:, 2], wi[:, 2], wo[:, 2], np.einsum("ij,ij->i", wi, h))
    np.testing.assert_allclose(g.vgroove_cc, vg / (wi[:, 2] * wo[:, 2]), rtol=1e-13)
    np.testing.assert_allclose(g.inv_4cc, 0.25 / (wi[:, 2] * wo[:, 2]), rtol=1e-15)


def test_tan2_h_keeps_relative_accuracy_at_the_specular_peak() -> None:
    """Near the mirror direction tan^2 theta_h ~ 1e-18: the unnormalised half vector keeps it to
    ~1e-15 relative (1 - cos^2 of the normalised one would be pure rounding noise)."""
    wi = spherical_to_vector(0.7, 0.0)
    wo = spherical_to_vector(0.7 + 2e-9, np.pi)
    g = MicrofacetGeometry(wi, wo)
    with mpmath.workdps(50):
        ref = MpGeometry.of(wi, wo).tan2_h
        assert abs(g.tan2_h[0] - ref) / ref <= 1e-14


def test_masked_pairs_are_neutral() -> None:
    """Below the horizon and wi = -wo: every cached term finite, the BRDF factors 0."""
    wi = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [1.0, 0.0, 0.0]])
    wo = np.array([[0.0, 0.0, -1.0], [-0.6, 0.0, -0.8], [-1.0, 0.0, 0.0]])
    g = MicrofacetGeometry(wi, wo)
    for arr in (g.tan2_h, g.tan2_i, g.cos_d_valid, g.one_minus_cos_d, g.vgroove_cc, g.inv_4cc):
        assert np.all(np.isfinite(arr))
    assert np.all(g.vgroove_cc == 0) and np.all(g.inv_4cc == 0) and np.all(g.diffuse_basis == 0)


def test_unique_lut_round_trip(rng) -> None:
    x = rng.integers(0, 50, 10_000).astype(float) / 7
    lut = UniqueLut.of(x)
    assert lut.inverse is not None and lut.values.size <= 50
    np.testing.assert_array_equal(lut.expand(lut.values), x)
    np.testing.assert_array_equal(lut.expand(np.stack([lut.values, 2 * lut.values]))[1], 2 * x)
    distinct = rng.random(1000)
    assert UniqueLut.of(distinct).inverse is None  # no repeats: no gather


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
