"""Microfacet masking-shadowing: separable Smith G1 (Beckmann exact and rational, GGX) and the V-groove G.

References
----------
R. L. Cook, K. E. Torrance, "A Reflectance Model for Computer Graphics", ACM TOG 1(1), 1982,
Sec. 4.1: the V-groove G (after Torrance & Sparrow 1967).
B. Walter, S. R. Marschner, H. Li, K. E. Torrance, "Microfacet Models for Refraction through
Rough Surfaces", EGSR 2007: eq. (23) G = G1(i) G1(o); exact Smith-Beckmann G1 eq. (25) (erf
form), its rational approximation eq. (27); Smith-GGX G1 eq. (34).
E. Heitz, "Understanding the Masking-Shadowing Function in Microfacet-Based BRDFs", JCGT 3(2),
2014, eq. (72): Lambda of GGX, G1 = 1 / (1 + Lambda).

The Smith terms take tan^2(theta) or cot(theta) of the direction, formed as (x^2 + y^2) / z^2
(:mod:`brdfdb.models.microfacet`) for full relative accuracy near the normal. The roughness is
floored at :data:`brdfdb.models.distributions.ALPHA_MIN`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike
from scipy import special

from brdfdb.models.distributions import SQRT_PI, floor_alpha
from brdfdb.safemath import FloatArray

#: Walter 2007 eq. (27): the rational Smith-Beckmann G1 is exactly 1 from a = 1.6 on.
RATIONAL_G1_CUTOFF = 1.6
#: Beyond a = 6, erf(a) and exp(-a^2)/(a sqrt(pi)) are within 2.2e-17 of 1 and 0: the exact
#: Smith-Beckmann G1 rounds to exactly 1 in float64 there.
EXACT_G1_ONE = 6.0


def _scaled(x: ArrayLike, k: float) -> FloatArray:
    """x * k as a fresh array (0-d included), to be worked on in place."""
    x = np.asarray(x, dtype=np.float64)
    return np.multiply(x, k, out=np.empty(x.shape))


def _below_cutoff(a: FloatArray, cutoff: float, formula: Callable[[FloatArray], FloatArray]) -> FloatArray:
    """formula(a) where a < cutoff, 1 elsewhere; when few directions are below the cut-off
    (smooth surfaces) only those are computed."""
    below = a < cutoff
    count = int(np.count_nonzero(below))
    if 4 * count > a.size:
        out = np.asarray(formula(np.minimum(a, cutoff)))  # clamp keeps the unused branch finite (a = inf)
        np.copyto(out, 1.0, where=~below)
        return out
    out = np.ones(a.shape)
    if count:
        idx = np.flatnonzero(below)
        out.flat[idx] = formula(a.flat[idx])
    return out


def _exact_g1(a: FloatArray) -> FloatArray:
    with np.errstate(under="ignore"):
        return 2.0 / (1.0 + special.erf(a) + np.exp(-a * a) / (SQRT_PI * a))


def _rational_g1(a: FloatArray) -> FloatArray:
    g = a * 2.181  # Horner, in place: this runs on every direction of every fit evaluation
    g += 3.535
    g *= a
    den = a * 2.577
    den += 2.276
    den *= a
    den += 1.0
    g /= den
    return g


def smith_g1_beckmann(cot: ArrayLike, m: float) -> FloatArray:
    """Exact Smith G1 for Beckmann, Walter 2007 eq. (25): 2 / (1 + erf(a) + exp(-a^2)/(a sqrt(pi))).

    Takes cot(theta) of the direction (inf at the normal); a = cot / m is Walter's a.
    """
    return _below_cutoff(_scaled(cot, 1.0 / floor_alpha(m)), EXACT_G1_ONE, _exact_g1)


def smith_g1_beckmann_rational(cot: ArrayLike, m: float) -> FloatArray:
    """Walter 2007 eq. (27), as in Mitsuba 3: (3.535a + 2.181a^2)/(1 + 2.276a + 2.577a^2), 1 for a >= 1.6.

    Takes cot(theta) (a = cot / m). Within 0.35 % of :func:`smith_g1_beckmann` (Walter's
    claim; measured 0.31 %); the product G1(i) G1(o) differs by up to 0.63 %. The fit overshoots
    1 slightly below the cut-off (at most 1.0000613, near a = 1.589); Mitsuba shares this.
    """
    return _below_cutoff(_scaled(cot, 1.0 / floor_alpha(m)), RATIONAL_G1_CUTOFF, _rational_g1)


def _ggx_root(tan2: ArrayLike, alpha: float) -> FloatArray:
    """sqrt(1 + alpha^2 tan^2), the one root of the GGX Smith terms, as a fresh array."""
    g = _scaled(tan2, alpha**2)
    g += 1.0
    return np.sqrt(g, out=g)


def ggx_lambda(tan2: ArrayLike, m: float) -> FloatArray:
    """Smith Lambda of GGX, (sqrt(1 + m^2 tan^2) - 1) / 2 (Heitz 2014 eq. 72; pbrt-v4
    ``TrowbridgeReitzDistribution::Lambda``); G1 = 1 / (1 + Lambda)."""
    lam = _ggx_root(tan2, floor_alpha(m))
    lam -= 1.0
    lam *= 0.5
    return lam


def smith_g1_ggx(tan2: ArrayLike, m: float) -> FloatArray:
    """Exact Smith G1 for GGX, Walter 2007 eq. (34): 2 / (1 + sqrt(1 + m^2 tan^2)) = 1 / (1 + Lambda)."""
    g = _ggx_root(tan2, floor_alpha(m))
    g += 1.0
    return np.divide(2.0, g, out=g)


#: Smith G1 forms and the direction quantity each takes ("cot": cot(theta), "tan2": tan^2(theta)).
SMITH_G1: dict[str, tuple[Callable[[ArrayLike, float], FloatArray], str]] = {
    "beckmann": (smith_g1_beckmann, "cot"),
    "beckmann_rational": (smith_g1_beckmann_rational, "cot"),
    "ggx": (smith_g1_ggx, "tan2"),
}


def projected_tan2(su: FloatArray, sv: FloatArray, alpha_u: float, alpha_v: float) -> FloatArray:
    """alpha_o^2 tan^2(theta) of a direction with slopes (s_u, s_v) = (w_u, w_v) / w_z, where
    alpha_o^2 = cos^2(phi) alpha_u^2 + sin^2(phi) alpha_v^2 is the roughness projected on its
    azimuth (Heitz 2014 Sec. 5): (s_u alpha_u)^2 + (s_v alpha_v)^2."""
    return (su * floor_alpha(alpha_u)) ** 2 + (sv * floor_alpha(alpha_v)) ** 2


def smith_g1_anisotropic(form: str, su: FloatArray, sv: FloatArray, alpha_u: float,
                         alpha_v: float) -> FloatArray:
    """Anisotropic Smith G1: the isotropic G1 of ``form`` (:data:`SMITH_G1`) at roughness alpha_o
    (Heitz 2014 Sec. 5.3: Lambda depends on alpha_o tan(theta) only), as Mitsuba 3's
    ``MicrofacetDistribution::smith_g1``."""
    g1, arg = SMITH_G1[form]
    t2 = projected_tan2(su, sv, alpha_u, alpha_v)
    if arg == "tan2":
        return g1(t2, 1.0)
    with np.errstate(divide="ignore"):
        return g1(1.0 / np.sqrt(t2), 1.0)  # cot of the projected roughness: a = 1 / (alpha_o tan)
