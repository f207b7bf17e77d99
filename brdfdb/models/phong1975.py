"""Phong's specular highlight around the mirror direction (heuristic), as a BRDF.

References
----------
B. T. Phong, "Illumination for Computer Generated Pictures", CACM 18(6), 311-317, 1975,
eq. (1)-(2): I = Ia + kd cos(i) + W(i) cos^n(s), with s the angle between the mirror direction
R of the light and the view direction V.
R. R. Lewis, "Making Shaders More Physically Plausible", Computer Graphics Forum 13(2), 1994,
Sec. 3: the normalisation (n + 2) / (2 pi) of the lobe.

BRDF form used here (both variants): the cos(i) of Phong's illumination equation is the
cos(theta_i) of the rendering equation, not part of f, so

* ``classic``:    f = kd / pi + ks (R.V)^n
* ``normalized``: f = kd / pi + ks (n + 2) / (2 pi) (R.V)^n

with R.V clamped at 0 and R = (-x, -y, z) the mirror of wi about the normal. Both are
reciprocal (R.V is symmetric in wi and wo). ``classic`` is *not* energy-normalised: its ks is the
peak value in sr^-1 and the specular albedo at normal incidence is 2 pi ks / (n + 2).
``normalized`` makes ks the specular albedo at normal incidence (exactly; lower elsewhere, as
the horizon cuts the lobe), so kd + ks <= 1 conserves energy. Phong's ambient term Ia is a
stand-in for indirect light, a property of the scene and not of the surface: it has no place in
a BRDF and is left out. Phong's W(i) (constant in practice) becomes the constant ks.

At n = 0 the lobe is 1 over the whole upper hemisphere (0^0 = 1, as numpy's power gives), also where
R.V <= 0; for any n > 0 it is 0 there. R.V is computed without cancellation error
(:func:`brdfdb.geometry.mirror_cosine`), so the lobe keeps full relative accuracy even where R.V is near 0.
The lobe machinery shared with Blinn-Phong is :mod:`brdfdb.models.cosine_lobe`.

Parameters
----------
========  ======  =========  =======  ==========================================================
name      unit    bounds     default  guide
========  ======  =========  =======  ==========================================================
kd        1       [0, 1]     0.5      per channel, linear: diffuse albedo (see lambert1760)
ks        sr^-1   [0, 1e6]   1        ``classic``: per channel, linear; peak of the lobe above kd/pi
ks        1       [0, 1]     0.5      ``normalized``: per channel, linear; specular albedo
n         1       [0, 1e6]   10       shared, log scale: 1-10 broad sheen, 100-1000 glossy
                                      plastic/paint, 1e4 and above near mirror
========  ======  =========  =======  ==========================================================
"""

from __future__ import annotations

from collections.abc import Sequence

import mpmath

from brdfdb.models.cosine_lobe import KS_ALBEDO, KS_PEAK, N_EXPONENT, CosinePowerLobe, LobeGeometry
from brdfdb.models.diffuse import KD
from brdfdb.models.reference import mirror_cosine_mp
from brdfdb.safemath import FloatArray


class _Phong(CosinePowerLobe):
    name = "phong1975"
    norm_k = 2
    specular_lobe = "mirror_cosine"

    def lobe_cosine(self, geom: LobeGeometry) -> FloatArray:
        return geom.base_r

    def lobe_cosine_mp(self, wi: Sequence[float], wo: Sequence[float]) -> mpmath.mpf:
        """R.V with R = (-x, -y, z) of wi."""
        return mirror_cosine_mp(wi, wo)


class PhongClassic(_Phong):
    """f = kd/pi + ks (R.V)^n, Phong 1975 eq. (2) in BRDF form; not energy-normalised."""

    variant = "classic"
    title = "Phong (classic)"
    reference = "Phong, CACM 18(6) 1975, eq. (2); BRDF f = kd/pi + ks (R.V)^n"
    normalized = False
    normalization = "peak"
    params = (KD, KS_PEAK, N_EXPONENT)


class PhongNormalized(_Phong):
    """f = kd/pi + ks (n+2)/(2 pi) (R.V)^n, Phong's lobe with Lewis' 1994 normalisation."""

    variant = "normalized"
    title = "Phong (energy-normalised, Lewis 1994)"
    reference = "Phong, CACM 18(6) 1975, eq. (2); normalisation (n+2)/(2 pi), Lewis, CGF 13(2) 1994"
    normalized = True
    normalization = "lewis1994"
    params = (KD, KS_ALBEDO, N_EXPONENT)


VARIANTS = (PhongClassic, PhongNormalized)
