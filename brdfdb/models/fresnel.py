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

import numpy as np
from numpy.typing import ArrayLike

from brdfdb.errors import BrdfdbError
from brdfdb.safemath import FloatArray, clamp01, safe_acos, safe_asin, safe_div

#: The Fresnel forms (the models' ``fresnel`` fact), in the order :func:`reflectance` takes them.
FORMS: tuple[str, ...] = ("conductor", "dielectric", "schlick", "none")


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


def reflectance(form: str, cos_theta: ArrayLike, *, eta: ArrayLike = 1.0, kappa: ArrayLike = 0.0,
                f0: ArrayLike = 0.0, one_minus_cos: ArrayLike | None = None) -> FloatArray:
    """F of one of the :data:`FORMS`, broadcasting its arguments numpy-style.

    ``conductor`` takes eta and kappa, ``dielectric`` eta, ``schlick`` F0 (and, where the caller
    has it without cancellation, ``one_minus_cos`` = 1 - cos_theta, which it then uses instead);
    ``none`` is 1, shaped as cos_theta. Arguments a form does not use are ignored.
    """
    if form == "conductor":
        return fresnel_conductor(cos_theta, eta, kappa)
    if form == "dielectric":
        return fresnel_dielectric(cos_theta, eta)
    if form == "schlick":
        x = 1.0 - clamp01(cos_theta) if one_minus_cos is None else one_minus_cos
        return fresnel_schlick_1mc(x, f0)
    if form == "none":
        return np.ones(np.shape(cos_theta))
    raise BrdfdbError(f"unknown Fresnel form {form!r}; known: {', '.join(FORMS)}")


def ior_from_f0(f0: ArrayLike) -> FloatArray:
    """The real index eta >= 1 whose normal-incidence reflectance is F0: (1 + sqrt F0) / (1 - sqrt F0).

    Inverse of :func:`normal_incidence` with kappa = 0 (F0 = ((eta - 1)/(eta + 1))^2); F0 < 1.
    """
    r = np.sqrt(np.asarray(f0, dtype=np.float64))
    return (1.0 + r) / (1.0 - r)


# ---------------------------------------------------------------------------------------------
# The Fresnel curve's own coordinates for a complex index


def index_circle(f0: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Centre and radius of the curve of equal normal-incidence reflectance in the (eta, kappa) plane.

    ((eta - 1)^2 + kappa^2) = F0 ((eta + 1)^2 + kappa^2) rearranges to the circle
    (eta - c)^2 + kappa^2 = rho^2 with c = (1 + F0) / (1 - F0), rho = 2 sqrt(F0) / (1 - F0)
    (an Apollonius circle of the points eta = +-1): every index with the same F0 lies on it,
    from the dielectric eta = (1 - sqrt F0) / (1 + sqrt F0) (angle pi) over the metals to the
    dielectric eta = (1 + sqrt F0) / (1 - sqrt F0) (angle 0). F0 < 1.
    """
    f0 = np.asarray(f0, dtype=np.float64)
    return (1.0 + f0) / (1.0 - f0), 2.0 * np.sqrt(np.maximum(f0, 0.0)) / (1.0 - f0)


def _arc_range(f0: FloatArray, eta_lo: float, eta_hi: float,
               kappa_hi: float) -> tuple[FloatArray, FloatArray]:
    """Angles (phi_lo, phi_hi) of the one arc of F0's circle inside the box (kappa >= 0).

    eta = c + rho cos(phi) falls with phi, so eta <= eta_hi gives phi_lo and eta >= eta_lo gives
    phi_hi; kappa = rho sin(phi) <= kappa_hi cuts out the middle of a circle with rho > kappa_hi,
    whose part with cos(phi) > 0 has eta > c > rho > kappa_hi >= eta_hi (c^2 - rho^2 = 1): outside
    the box. So with kappa_hi >= eta_hi the arc is always one interval (checked by the callers).
    """
    if not (0.0 < eta_lo < eta_hi <= kappa_hi):
        raise ValueError(f"arc coordinates need 0 < eta_lo < eta_hi <= kappa_hi, got "
                         f"{eta_lo}, {eta_hi}, {kappa_hi}")
    c, rho = index_circle(f0)
    rho = np.maximum(rho, 1e-300)
    phi_hi = safe_acos((eta_lo - c) / rho)
    phi_lo = safe_acos((eta_hi - c) / rho)
    cut = np.pi - safe_asin(kappa_hi / rho)  # used only where rho > kappa_hi
    return np.maximum(phi_lo, np.where(rho > kappa_hi, cut, 0.0)), phi_hi


def arc_f0_max(eta_lo: float, eta_hi: float, kappa_hi: float) -> float:
    """The largest F0 in the box: F0 grows with kappa (d F0 / d kappa^2 = 4 eta / den^2 > 0) and,
    at fixed kappa, has one minimum in eta, so it peaks at kappa_hi and an end of the eta range."""
    return float(max(normal_incidence(eta_lo, kappa_hi), normal_incidence(eta_hi, kappa_hi)))


def index_from_arc(f0: ArrayLike, t: ArrayLike, eta_lo: float, eta_hi: float,
                   kappa_hi: float) -> tuple[FloatArray, FloatArray]:
    """(eta, kappa) at normal-incidence reflectance F0 and position t in [0, 1] along its arc.

    t = 0 is the arc's end nearest kappa = 0 with eta < 1, t = 1 its other end (large eta or
    kappa = kappa_hi); the arcs of F0 in [0, :func:`arc_f0_max`] cover the box
    [eta_lo, eta_hi] x [0, kappa_hi] once. Results are clipped into the box against rounding.
    """
    f0 = np.clip(np.asarray(f0, dtype=np.float64), 0.0, arc_f0_max(eta_lo, eta_hi, kappa_hi))
    phi_lo, phi_hi = _arc_range(f0, eta_lo, eta_hi, kappa_hi)
    phi = phi_hi + (phi_lo - phi_hi) * np.clip(t, 0.0, 1.0)
    c, rho = index_circle(f0)
    return np.clip(c + rho * np.cos(phi), eta_lo, eta_hi), np.clip(rho * np.sin(phi), 0.0, kappa_hi)


def arc_from_index(eta: ArrayLike, kappa: ArrayLike, eta_lo: float, eta_hi: float,
                   kappa_hi: float) -> tuple[FloatArray, FloatArray]:
    """Inverse of :func:`index_from_arc`: (F0, t) of an index inside the box."""
    eta = np.asarray(eta, dtype=np.float64)
    kappa = np.asarray(kappa, dtype=np.float64)
    f0 = normal_incidence(eta, kappa)
    c, _ = index_circle(f0)
    phi = np.arctan2(kappa, eta - c)
    phi_lo, phi_hi = _arc_range(f0, eta_lo, eta_hi, kappa_hi)
    span = phi_lo - phi_hi
    t = np.where(np.abs(span) > 0.0, (phi - phi_hi) / np.where(span == 0.0, 1.0, span), 0.0)
    return f0, np.clip(t, 0.0, 1.0)
