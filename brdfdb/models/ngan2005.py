"""Two-lobe microfacet reflection: two Walter 2007 lobes of different roughness, one Fresnel.

References
----------
A. Ngan, F. Durand, W. Matusik, "Experimental Analysis of BRDF Models", EGSR 2005, Sec. 5: fitted
to the MERL measurements, single-lobe models miss the broad sheen around the sharp highlight of
metals and specular plastics, and a second specular lobe (another roughness) removes most of the
error.
B. Walter, S. R. Marschner, H. Li, K. E. Torrance, "Microfacet Models for Refraction through
Rough Surfaces", EGSR 2007: each lobe is eq. (20) with eq. (23) separable Smith masking; Beckmann
D eq. (25) with Walter's rational G1 eq. (27) (as Mitsuba 3), GGX D eq. (33) with G1 eq. (34).
C. Schlick, "An Inexpensive BRDF Model for Physically-based Rendering", CGF 13(3), 1994, eq. (15).

    f = kd / pi + F(wi.H) [ks1 D(m1) G(m1) + ks2 D(m2) G(m2)] / (4 cos theta_i cos theta_o)

Both lobes see the same Schlick Fresnel (one surface, one index). Each D is normalised, so with
F = 1 and kd = 0 the albedo is at most ks1 + ks2 (energy needs ks1 + ks2 <= 1, not enforced:
Ngan's fits let the lobes' weights float). The two lobes are interchangeable: (ks1, m1, ks2, m2)
and (ks2, m2, ks1, m1) are the same BRDF; the fit reports the one it found (by convention, read
the sharper lobe as the specular highlight and the broader one as sheen).

Variants: ``ggx_schlick`` (default), ``beckmann_schlick``.

Parameters
----------
=====  ====  =========  =======  ============================================================
name   unit  bounds     default  guide
=====  ====  =========  =======  ============================================================
kd     1     [0, 1]     0        per channel, linear: optional Lambertian albedo
ks1    1     [0, 1]     0.5      per channel, linear: weight of the first lobe
ks2    1     [0, 1]     0.5      per channel, linear: weight of the second lobe
m1     1     [1e-4, 1]  0.05     shared, log: roughness of the first lobe (sharp highlight)
m2     1     [1e-4, 1]  0.3      shared, log: roughness of the second lobe (broad sheen)
F0     1     [0, 1]     0.04     per channel: Schlick reflectance at normal incidence
=====  ====  =========  =======  ============================================================
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import ClassVar

import mpmath
from numpy.typing import ArrayLike

from brdfdb.models.base import Geometry, Model, ParamValues
from brdfdb.models.channel_values import shared
from brdfdb.models.distributions import DISTRIBUTIONS
from brdfdb.models.masking import SMITH_G1
from brdfdb.models.microfacet import F0, KD, KS, M, MicrofacetGeometry, fresnel_on
from brdfdb.models.reference import DISTRIBUTIONS_MP, SMITH_G1_MP, MpGeometry, channels_mp, reflectance_mp
from brdfdb.safemath import FloatArray

KS1 = replace(KS, name="ks1", default=0.5, guide="weight of the first (sharper) lobe")
KS2 = replace(KS, name="ks2", default=0.5, guide="weight of the second (broader) lobe")
M1 = replace(M, name="m1", default=0.05, guide="roughness (alpha) of the first lobe: the sharp highlight")
M2 = replace(M, name="m2", default=0.3, guide="roughness (alpha) of the second lobe: the broad sheen")


def _geom(geom: Geometry) -> MicrofacetGeometry:
    return geom if isinstance(geom, MicrofacetGeometry) else MicrofacetGeometry(geom.wi, geom.wo)


class _TwoLobe(Model):
    name = "ngan2005"
    category = "renderer"
    reference = ("Ngan, Durand & Matusik, EGSR 2005, Sec. 5 (two lobes); each lobe Walter et al., "
                 "EGSR 2007, eq. (20), (23); Schlick 1994 eq. (15)")
    normalization = "walter2007"
    ks_to_walter = 1.0
    specular_lobe = "microfacet"
    specular_lobes = 2
    fresnel = "schlick"
    g1: ClassVar[str]
    params = (KD, KS1, KS2, M1, M2, F0)

    def prepare(self, wi: ArrayLike, wo: ArrayLike) -> MicrofacetGeometry:
        return MicrofacetGeometry(wi, wo)

    def lobe(self, m: float, geom: MicrofacetGeometry) -> FloatArray:
        """D G1 G1 / (4 cos cos) of roughness m, (N,), 0 where masked."""
        g1, arg = SMITH_G1[self.g1]
        lut_h, lut_i, lut_o = geom.lut_h, geom.smith_arg(arg, "i"), geom.smith_arg(arg, "o")
        spec = lut_h.expand(DISTRIBUTIONS[self.distribution](lut_h.values, m))
        spec *= lut_i.expand(g1(lut_i.values, m))
        spec *= lut_o.expand(g1(lut_o.values, m))
        spec *= geom.inv_4cc
        return spec

    def lobes(self, params: ParamValues, geom: Geometry) -> dict[str | None, FloatArray]:
        g = _geom(geom)
        lut = g.lut_1mc
        fres = lut.expand(fresnel_on("schlick", params, lut.values))  # (C, N)
        return {"kd": g.diffuse_basis, "ks1": (fres * self.lobe(shared(params, "m1"), g)).T,
                "ks2": (fres * self.lobe(shared(params, "m2"), g)).T}

    def reference_mp(self, params: ParamValues, wi: Sequence[float], wo: Sequence[float]) -> list:
        """kd/pi + F [ks1 D G (m1) + ks2 D G (m2)] / (4 cos cos), textbook D, G1 and Schlick, in mpmath."""
        count, ch = channels_mp(params, ["kd", "ks1", "ks2", "F0"])
        geo = MpGeometry.of(wi, wo)
        if geo is None:
            return [mpmath.mpf(0)] * count
        lobes = [self._lobe_mp(shared(params, name), geo) for name in ("m1", "m2")]
        return [ch["kd"][c] / mpmath.pi + reflectance_mp("schlick", geo, f0=ch["F0"][c])
                * (ch["ks1"][c] * lobes[0] + ch["ks2"][c] * lobes[1]) for c in range(count)]

    def _lobe_mp(self, m: float, geo: MpGeometry) -> mpmath.mpf:
        g1 = SMITH_G1_MP[self.g1]
        d = DISTRIBUTIONS_MP[self.distribution](geo.tan2_h, m)
        return d * g1(geo.tan2_i, m) * g1(geo.tan2_o, m) / (4 * geo.cos_i * geo.cos_o)


class TwoLobeGgxSchlick(_TwoLobe):
    """Two GGX lobes with exact Smith masking and one Schlick Fresnel."""

    variant = "ggx_schlick"
    title = "Two-lobe microfacet (GGX D, exact Smith G, Schlick Fresnel)"
    distribution = "ggx"
    masking = "smith"
    g1 = "ggx"


class TwoLobeBeckmannSchlick(_TwoLobe):
    """Two Beckmann lobes with Walter's rational Smith masking (Mitsuba 3) and one Schlick Fresnel."""

    variant = "beckmann_schlick"
    title = "Two-lobe microfacet (Beckmann D, rational Smith (Mitsuba) G, Schlick Fresnel)"
    distribution = "beckmann"
    masking = "smith_rational"
    g1 = "beckmann_rational"


VARIANTS = (TwoLobeGgxSchlick, TwoLobeBeckmannSchlick)
