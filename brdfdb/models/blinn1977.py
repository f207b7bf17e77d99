"""Blinn-Phong: Phong's lobe on the half vector (heuristic), as a BRDF.

References
----------
J. F. Blinn, "Models of Light Reflection for Computer Synthesized Pictures", SIGGRAPH 1977,
Sec. "The Phong model" and distribution D1 = cos^c(alpha), alpha the angle between the normal N
and the half vector H = (L + V) / |L + V|.
T. Akenine-Moller, E. Haines, N. Hoffman, *Real-Time Rendering*, 3rd ed., 2008, Sec. 7.6,
eq. (7.48): the normalisation (n + 8) / (8 pi).

BRDF form used here (both variants; Blinn's cos(i) belongs to the rendering equation):

* ``classic``:    f = kd / pi + ks (N.H)^n
* ``normalized``: f = kd / pi + ks (n + 8) / (8 pi) (N.H)^n

Both are reciprocal (H is symmetric in wi and wo). For wi = -wo the half vector is zero; both
directions cannot then be above the horizon, so the shared mask already returns 0 there.
``classic`` is not energy-normalised: ks is the lobe's peak in sr^-1. In ``normalized`` the
(n + 8) / (8 pi) factor is an approximation: with ks = 1 the directional albedo is exactly 1
at n = 0 and tends to 1 for large n at normal incidence, but it peaks at 1.075 near n = 10 at
normal incidence (and falls below 1 away from it), so kd + ks <= 1 conserves energy only to
within about 8 %.

Parameters
----------
========  ======  =========  =======  ==========================================================
name      unit    bounds     default  guide
========  ======  =========  =======  ==========================================================
kd        1       [0, 1]     0.5      per channel, linear: diffuse albedo (see lambert1760)
ks        sr^-1   [0, 1e6]   1        ``classic``: per channel, linear; peak of the lobe above kd/pi
ks        1       [0, 1]     0.5      ``normalized``: per channel, linear; about the specular albedo
n         1       [0, 1e6]   10       shared, log scale: 1-10 broad sheen, 100-1000 glossy
                                      plastic/paint, 1e4 and above near mirror (a Blinn n is
                                      about 4 times the Phong n of the same highlight)
========  ======  =========  =======  ==========================================================
"""

from __future__ import annotations

from collections.abc import Sequence

import mpmath

from brdfdb.models.cosine_lobe import KS_ALBEDO, KS_PEAK, N_EXPONENT, CosinePowerLobe, LobeGeometry
from brdfdb.models.diffuse import KD
from brdfdb.models.reference import half_cosine_mp
from brdfdb.safemath import FloatArray


class _BlinnPhong(CosinePowerLobe):
    name = "blinn1977"
    norm_k = 8
    specular_lobe = "half_cosine"

    def lobe_cosine(self, geom: LobeGeometry) -> FloatArray:
        return geom.base_h

    def lobe_cosine_mp(self, wi: Sequence[float], wo: Sequence[float]) -> mpmath.mpf:
        """N.H with H = (wi + wo) / |wi + wo|; 0 for a zero half vector."""
        return half_cosine_mp(wi, wo)


class BlinnPhongClassic(_BlinnPhong):
    """f = kd/pi + ks (N.H)^n, Blinn 1977 (distribution D1) in BRDF form; not energy-normalised."""

    variant = "classic"
    title = "Blinn-Phong (classic)"
    reference = "Blinn, SIGGRAPH 1977, D1 = (N.H)^c; BRDF f = kd/pi + ks (N.H)^n"
    normalized = False
    normalization = "peak"
    params = (KD, KS_PEAK, N_EXPONENT)


class BlinnPhongNormalized(_BlinnPhong):
    """f = kd/pi + ks (n+8)/(8 pi) (N.H)^n (Real-Time Rendering 3rd ed., eq. 7.48); approximate."""

    variant = "normalized"
    title = "Blinn-Phong (normalised, (n+8)/(8 pi))"
    reference = "Blinn, SIGGRAPH 1977; normalisation (n+8)/(8 pi), Akenine-Moller et al., RTR3 eq. 7.48"
    normalized = True
    normalization = "rtr_8pi"
    params = (KD, KS_ALBEDO, N_EXPONENT)


VARIANTS = (BlinnPhongClassic, BlinnPhongNormalized)
