"""Normalised microfacet distributions D: Beckmann, GGX (Trowbridge-Reitz) and Cook-Torrance's Gaussian.

References
----------
P. Beckmann, A. Spizzichino, *The Scattering of Electromagnetic Waves from Rough Surfaces*, 1963.
R. L. Cook, K. E. Torrance, "A Reflectance Model for Computer Graphics", ACM TOG 1(1), 1982,
Sec. 4.1 (Beckmann and Gaussian D).
B. Walter, S. R. Marschner, H. Li, K. E. Torrance, "Microfacet Models for Refraction through
Rough Surfaces", EGSR 2007: eq. (4) the normalisation, Beckmann D eq. (25), GGX D eq. (33).

Every D here is *normalised*: the integral of D(h) cos(theta_h) over the hemisphere is 1
(Walter 2007 eq. 4). Every D is written in tan^2(theta_h), computed from the *unnormalised*
half vector h = wi + wo as (h_x^2 + h_y^2) / h_z^2 (:mod:`brdfdb.models.microfacet`):
floating-point addition is correctly rounded, so this keeps full relative accuracy even at a
sharp peak (m = 1e-4), where the cosine of the normalised half vector would lose it.

``m`` is the RMS slope of the microfacets (Beckmann's m = Walter's alpha_b = Mitsuba's
``alpha``; for GGX alpha_g, the same scale parameter). It is floored at ``ALPHA_MIN`` = 1e-4
(pbrt-v4 floors alpha likewise) so that no expression divides by zero.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike
from scipy import special

from brdfdb.safemath import FloatArray

#: Smallest roughness used in any expression (the declared lower bound of m).
ALPHA_MIN = 1e-4
SQRT_PI = float(np.sqrt(np.pi))


def floor_alpha(m: float) -> float:
    """m as a float, floored at ALPHA_MIN."""
    return max(float(m), ALPHA_MIN)


def beckmann_d(tan2_h: ArrayLike, m: float) -> FloatArray:
    """Beckmann: exp(-tan^2/m^2) / (pi m^2 cos^4), Walter 2007 eq. (25); 0 where exp underflows."""
    t = np.asarray(tan2_h, dtype=np.float64)
    m2 = floor_alpha(m) ** 2
    with np.errstate(under="ignore", over="ignore"):
        return np.exp(-t / m2) * (1.0 + t) ** 2 / (np.pi * m2)  # 1/cos^4 = (1 + tan^2)^2


def ggx_d(tan2_h: ArrayLike, m: float) -> FloatArray:
    """GGX / Trowbridge-Reitz: m^2 / (pi cos^4 (m^2 + tan^2)^2), Walter 2007 eq. (33)."""
    t = np.asarray(tan2_h, dtype=np.float64)
    m2 = floor_alpha(m) ** 2
    return m2 * ((1.0 + t) / (m2 + t)) ** 2 / np.pi


def gaussian_integral(m: float) -> float:
    """I(m) = int_0^{pi/2} exp(-(a/m)^2) sin(2a) da, in closed form.

    Completing the square in exp(-a^2/m^2 + 2ia) gives the half-line part m F(m) (F: Dawson's
    integral) minus the tail beyond pi/2, which is Im of -(sqrt(pi)/2) m exp(-pi^2/(4m^2))
    w(m + i pi/(2m)) (w: Faddeeva function); the tail vanishes below m ~ 0.2.
    """
    m = floor_alpha(m)
    y = np.pi / (2.0 * m)
    with np.errstate(under="ignore"):
        tail = 0.5 * SQRT_PI * m * np.exp(-y * y) * np.imag(special.wofz(m + 1j * y))
    return float(m * special.dawsn(m) + tail)


def gaussian_norm(m: float) -> float:
    """c such that the Gaussian D = c exp(-(theta_h/m)^2) has int D cos d omega = 1: 1/(pi I(m))."""
    return 1.0 / (np.pi * gaussian_integral(m))


def gaussian_d(tan2_h: ArrayLike, m: float) -> FloatArray:
    """Cook-Torrance 1982 Gaussian D = c exp(-(theta_h/m)^2), c from :func:`gaussian_norm`."""
    m = floor_alpha(m)
    theta_h = np.arctan(np.sqrt(np.asarray(tan2_h, dtype=np.float64)))
    with np.errstate(under="ignore"):
        return gaussian_norm(m) * np.exp(-((theta_h / m) ** 2))


#: Distribution name (the models' ``distribution`` fact) -> D(tan^2 theta_h, m).
DISTRIBUTIONS: dict[str, Callable[[ArrayLike, float], FloatArray]] = {
    "beckmann": beckmann_d,
    "ggx": ggx_d,
    "gaussian": gaussian_d,
}


def anisotropic_exponent(su: FloatArray, sv: FloatArray, alpha_u: float, alpha_v: float) -> FloatArray:
    """(s_u / alpha_u)^2 + (s_v / alpha_v)^2 for the half vector's slopes s = h_u/h_z, h_v/h_z:
    tan^2(theta_h) (cos^2(phi_h)/alpha_u^2 + sin^2(phi_h)/alpha_v^2), Heitz 2014 Sec. 5."""
    return (su / floor_alpha(alpha_u)) ** 2 + (sv / floor_alpha(alpha_v)) ** 2


def ggx_d_anisotropic(su: FloatArray, sv: FloatArray, alpha_u: float, alpha_v: float) -> FloatArray:
    """Anisotropic GGX (Heitz 2014 Sec. 5): 1 / (pi au av cos^4 (1 + e)^2), e the exponent above,
    written with 1/cos^4 = (1 + tan^2)^2; alpha_u = alpha_v gives :func:`ggx_d`."""
    e = anisotropic_exponent(su, sv, alpha_u, alpha_v)
    t = su * su + sv * sv
    return ((1.0 + t) / (1.0 + e)) ** 2 / (np.pi * floor_alpha(alpha_u) * floor_alpha(alpha_v))


def beckmann_d_anisotropic(su: FloatArray, sv: FloatArray, alpha_u: float, alpha_v: float) -> FloatArray:
    """Anisotropic Beckmann (Heitz 2014 Sec. 5): exp(-e) / (pi au av cos^4); 0 where exp underflows."""
    e = anisotropic_exponent(su, sv, alpha_u, alpha_v)
    t = su * su + sv * sv
    with np.errstate(under="ignore", over="ignore"):
        return np.exp(-e) * (1.0 + t) ** 2 / (np.pi * floor_alpha(alpha_u) * floor_alpha(alpha_v))


#: Distribution name -> anisotropic D(s_u, s_v, alpha_u, alpha_v).
ANISOTROPIC_DISTRIBUTIONS: dict[str, Callable[..., FloatArray]] = {
    "beckmann": beckmann_d_anisotropic,
    "ggx": ggx_d_anisotropic,
}
