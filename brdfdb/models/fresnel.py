"""Fresnel reflectance for unpolarised light: conductor (complex index), dielectric, Schlick.

References
----------
M. Born, E. Wolf, *Principles of Optics*, 7th ed., 1999, Sec. 1.5.2 (Fresnel formulae) and
Sec. 14.2 (absorbing media: replace the real index by the complex n = eta + i kappa).
R. L. Cook, K. E. Torrance, "A Reflectance Model for Computer Graphics", ACM TOG 1(1), 1982,
Sec. 4.1 and appendix (unpolarised F as the mean of the s and p reflectances).
C. Schlick, "An Inexpensive BRDF Model for Physically-based Rendering", Computer Graphics
Forum 13(3), 1994, eq. (15): F = F0 + (1 - F0) (1 - cos)^5.

All functions take the cosine c of the angle between the incident direction and the
(micro)facet normal (for microfacet BRDFs c = wi.H = cos theta_d), clamp it to [0, 1], and
broadcast their arguments numpy-style; the result is in [0, 1].

Numerics. The textbook form r_s = |c - u|^2 / |c + u|^2 with u = sqrt(n^2 - sin^2) cancels
catastrophically when n is near 1 (and gives 0/0 at c = 0, n = 1). With w = n^2 - 1 and
u^2 = c^2 + w the differences are rewritten without subtraction:

    c - u = -w / (c + u),        n^2 c - u = w (c^2 (n^2 + 1) - 1) / (n^2 c + u),

so  R_s = |w|^2 / |c + u|^4  and  R_p = |w|^2 |c^2 (w + 2) - 1|^2 / |(w + 1) c + u|^4,
with w = (eta - 1)(eta + 1) - kappa^2 + 2 i eta kappa computed without cancelling at eta = 1.
At eta = 1, kappa = 0 this gives exactly 0 at every angle; at c = 0 it gives exactly 1
(w != 0). Mitsuba 3 (``fresnel_conductor`` in ``include/mitsuba/render/fresnel.h``) evaluates
the same quantity in the Moeller (1988) real form; the two agree to float32 rounding.
"""

from __future__ import annotations

import mpmath
import numpy as np
from numpy.typing import ArrayLike

from brdfdb.safemath import FloatArray, clamp01, safe_div


def fresnel_conductor(cos_theta: ArrayLike, eta: ArrayLike, kappa: ArrayLike) -> FloatArray:
    """Unpolarised reflectance (R_s + R_p) / 2 of a medium with index eta + i kappa (kappa >= 0).

    eta < 1 is allowed (noble metals in the visible; a dielectric with eta < 1 gives total
    internal reflection, F = 1, past the critical angle).
    """
    c = clamp01(cos_theta)
    eta = np.asarray(eta, dtype=np.float64)
    kappa = np.asarray(kappa, dtype=np.float64)
    w = ((eta - 1.0) * (eta + 1.0) - kappa * kappa) + 2j * eta * kappa  # n^2 - 1
    u = np.sqrt(c * c + w)  # principal root: Re u >= 0, so |c + u| >= c
    w_abs2 = w.real**2 + w.imag**2
    s_den = np.abs(c + u) ** 4
    q = c * c * (w + 2.0) - 1.0
    p_den = np.abs((w + 1.0) * c + u) ** 4
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        r_s = safe_div(w_abs2, s_den)  # 0/0 only at c = 0 with w = 0 (eta = 1): F = 0 there
        r_p = safe_div(w_abs2 * (q.real**2 + q.imag**2), p_den)
    return np.minimum(0.5 * (r_s + r_p), 1.0)


def fresnel_dielectric(cos_theta: ArrayLike, eta: ArrayLike) -> FloatArray:
    """Unpolarised reflectance of a dielectric with relative index eta = n_int / n_ext.

    Light arrives from the exterior side (c >= 0), as for the specular layer of Mitsuba's
    ``roughplastic`` (``eta = int_ior / ext_ior``). For eta >= 1 everything is real.
    """
    eta = np.asarray(eta, dtype=np.float64)
    if np.any(eta < 1.0):
        return fresnel_conductor(cos_theta, eta, 0.0)
    c = clamp01(cos_theta)
    w = (eta - 1.0) * (eta + 1.0)
    u = np.sqrt(c * c + w)  # = eta cos(theta_t)
    q = c * c * (w + 2.0) - 1.0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        r_s = safe_div(w * w, (c + u) ** 4)
        r_p = safe_div((w * q) ** 2, ((w + 1.0) * c + u) ** 4)
    return np.minimum(0.5 * (r_s + r_p), 1.0)


def fresnel_schlick(cos_theta: ArrayLike, f0: ArrayLike) -> FloatArray:
    """Schlick (1994) eq. (15): F0 + (1 - F0)(1 - c)^5, F0 the reflectance at normal incidence."""
    c = clamp01(cos_theta)
    f0 = np.asarray(f0, dtype=np.float64)
    return f0 + (1.0 - f0) * (1.0 - c) ** 5


def fresnel_schlick_1mc(one_minus_cos: ArrayLike, f0: ArrayLike) -> FloatArray:
    """Schlick from 1 - c directly: near normal incidence 1 - c cancels if formed from c."""
    x = clamp01(one_minus_cos)
    f0 = np.asarray(f0, dtype=np.float64)
    return f0 + (1.0 - f0) * x**5


def normal_incidence(eta: ArrayLike, kappa: ArrayLike = 0.0) -> FloatArray:
    """F at c = 1: ((eta - 1)^2 + kappa^2) / ((eta + 1)^2 + kappa^2) (e.g. F0 for Schlick)."""
    eta = np.asarray(eta, dtype=np.float64)
    kappa = np.asarray(kappa, dtype=np.float64)
    return ((eta - 1.0) ** 2 + kappa**2) / ((eta + 1.0) ** 2 + kappa**2)


# ---------------------------------------------------------------------------------------------
# mpmath references (textbook forms, evaluated at the caller's working precision)


def fresnel_conductor_mp(cos_theta: mpmath.mpf, eta: mpmath.mpf, kappa: mpmath.mpf) -> mpmath.mpf:
    """Textbook (R_s + R_p)/2 with complex index, u = sqrt(n^2 - sin^2 theta) (Born & Wolf)."""
    c = min(max(mpmath.mpf(cos_theta), mpmath.mpf(0)), mpmath.mpf(1))
    n = mpmath.mpc(eta, kappa)
    if n == 1:
        return mpmath.mpf(0)
    u = mpmath.sqrt(n * n - (1 - c * c))
    r_s = abs((c - u) / (c + u)) ** 2
    r_p = abs((n * n * c - u) / (n * n * c + u)) ** 2
    return (r_s + r_p) / 2


def fresnel_schlick_mp(one_minus_cos: mpmath.mpf, f0: mpmath.mpf) -> mpmath.mpf:
    """Schlick (1994) eq. (15), taking 1 - cos theta."""
    x = min(max(mpmath.mpf(one_minus_cos), mpmath.mpf(0)), mpmath.mpf(1))
    return f0 + (1 - f0) * x**5
