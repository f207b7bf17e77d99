"""Microfacet distributions D: normalisation by quadrature, limits, mpmath references.

References: Walter et al. 2007 eq. (4) (int D cos d omega = 1), (25), (33); Cook & Torrance
1982 (Gaussian D). Integrals by scipy quadrature and 50-digit mpmath; closed forms
hand-derived in the docstrings.
"""

from __future__ import annotations

import itertools

import mpmath
import numpy as np
import pytest
from scipy import integrate

from brdfdb.models.distributions import DISTRIBUTIONS, beckmann_d, gaussian_integral, gaussian_norm
from brdfdb.models.reference import beckmann_d_mp, gaussian_norm_mp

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
