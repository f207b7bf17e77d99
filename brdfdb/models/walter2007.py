"""Renderer-matching microfacet reflection (Walter et al. 2007), as in Mitsuba 3.

References
----------
B. Walter, S. R. Marschner, H. Li, K. E. Torrance, "Microfacet Models for Refraction through
Rough Surfaces", EGSR 2007: eq. (20) f = F D G / (4 |i.n| |o.n|); eq. (23) separable Smith
G = G1(i) G1(o); Beckmann D and exact G1 eq. (25); rational G1 eq. (27); GGX D eq. (33) and
G1 eq. (34). Mitsuba 3: ``src/bsdfs/roughconductor.cpp``, ``roughplastic.cpp`` and
``include/mitsuba/render/microfacet.h`` (``MicrofacetDistribution::eval``, ``smith_g1``).

    f = kd / pi + ks F(wi.H) D(H) G1(wi) G1(wo) / (4 cos theta_i cos theta_o)

D is normalised (int D cos theta_h d omega = 1), so with ks = 1 and kd = 0 the directional
albedo is at most 1. alpha is Beckmann's m (RMS slope), the same number as Mitsuba's
``alpha``.

Masking: Mitsuba 3 uses Walter's rational approximation (eq. 27) for Smith-Beckmann and the
exact form for GGX; the ``beckmann_*`` variants copy that. The ``beckmann_exact_*`` variants
use the exact erf form (eq. 25); the two differ by up to about 0.6 % in G1(i) G1(o). pbrt-v4
has no Beckmann distribution at all (only ``TrowbridgeReitzDistribution``, exact Smith GGX
Lambda); pbrt-v3's ``BeckmannDistribution::Lambda`` used the same rational approximation.

Fresnel: ``conductor`` (complex eta + i kappa, Mitsuba ``roughconductor``), ``schlick`` (F0),
``dielectric`` (real eta = int_ior / ext_ior: the specular layer of Mitsuba ``roughplastic``
with ``diffuse_reflectance`` 0 — Mitsuba's diffuse layer is *not* kd/pi, see TOOLCHAIN.md, so
kd here is a plain Lambertian term, not the plastic's internal scattering).

Mitsuba's ``eval`` returns f cos(theta_o) with ``si.wi`` the light-side direction; since f is
reciprocal, which of wi/wo plays ``si.wi`` does not matter for f.

Variants: ``{beckmann, beckmann_exact, ggx}_{conductor, schlick, dielectric}``; the first,
``walter2007:ggx_conductor``, is the default.

Parameters
----------
=====  ====  ==========  =======  ============================================================
name   unit  bounds      default  guide
=====  ====  ==========  =======  ============================================================
kd     1     [0, 1]      0        per channel, linear: optional Lambertian albedo (0: none)
ks     1     [0, 1]      1        per channel, linear: Mitsuba ``specular_reflectance``
m      1     [1e-4, 1]   0.1      shared, log: alpha; 0.001-0.01 slight imperfection,
                                  0.1-0.3 rough, 0.3-0.7 extremely rough
eta    1     [0.01, 10]  1.5      ``conductor``, per channel: real index (Mitsuba ``eta``)
kappa  1     [0, 20]     0        ``conductor``, per channel: extinction (Mitsuba ``k``)
F0     1     [0, 1]      0.04     ``schlick``, per channel: reflectance at normal incidence
eta    1     [1, 10]     1.5      ``dielectric``, shared: int_ior/ext_ior; 1.49 acrylic, 1.5 glass
=====  ====  ==========  =======  ============================================================
"""

from __future__ import annotations

from typing import ClassVar

import mpmath

from brdfdb.models.base import ParamValues
from brdfdb.models.microfacet import (
    DISTRIBUTIONS,
    DISTRIBUTIONS_MP,
    FRESNEL_PARAMS,
    KD,
    KS,
    SMITH_G1,
    SMITH_G1_MP,
    M,
    MicrofacetGeometry,
    MicrofacetModel,
    MpGeometry,
    shared_value,
)
from brdfdb.safemath import FloatArray

#: variant stem -> (distribution, Smith G1 form)
SHAPES: dict[str, tuple[str, str]] = {
    "ggx": ("ggx", "ggx"),
    "beckmann": ("beckmann", "beckmann_rational"),
    "beckmann_exact": ("beckmann", "beckmann"),
}


class _Walter(MicrofacetModel):
    name = "walter2007"
    category = "renderer"
    reference = "Walter et al., EGSR 2007, eq. (20) f = F D G / (4 cos_i cos_o), G = G1 G1 (eq. 23)"
    distribution: ClassVar[str]
    masking: ClassVar[str] = "smith"  # separable Smith G = G1(wi) G1(wo), the G1 form in ``g1``
    g1: ClassVar[str]

    def specular(self, params: ParamValues, geom: MicrofacetGeometry) -> FloatArray:
        m = shared_value(params, "m")
        g1, arg = SMITH_G1[self.g1]
        lut_h, lut_i, lut_o = geom.lut_h, geom.smith_arg(arg, "i"), geom.smith_arg(arg, "o")
        spec = lut_h.expand(DISTRIBUTIONS[self.distribution](lut_h.values, m))
        spec *= lut_i.expand(g1(lut_i.values, m))
        spec *= lut_o.expand(g1(lut_o.values, m))
        spec *= geom.inv_4cc
        return spec

    def specular_mp(self, params: ParamValues, geo: MpGeometry) -> mpmath.mpf:
        m = shared_value(params, "m")
        g1 = SMITH_G1_MP[self.g1]
        d = DISTRIBUTIONS_MP[self.distribution](geo.tan2_h, m)
        return d * g1(geo.tan2_i, m) * g1(geo.tan2_o, m) / (4 * geo.cos_i * geo.cos_o)


def _variant(stem: str, fresnel: str) -> type[_Walter]:
    dist, g1 = SHAPES[stem]
    masking = {"ggx": "exact Smith", "beckmann_rational": "rational Smith (Mitsuba)",
               "beckmann": "exact erf Smith"}[g1]
    attrs = {
        "variant": f"{stem}_{fresnel}",
        "title": f"Walter 2007 microfacet ({dist.upper() if dist == 'ggx' else 'Beckmann'} D, "
                 f"{masking} G, {fresnel} Fresnel)",
        "distribution": dist,
        "g1": g1,
        "fresnel": fresnel,
        "params": (KD, KS, M, *FRESNEL_PARAMS[fresnel]),
        "__doc__": f"Walter 2007, {dist} D with {masking} masking and {fresnel} Fresnel.",
        "__module__": __name__,
    }
    name = "Walter" + "".join(s.capitalize() for s in f"{stem}_{fresnel}".split("_"))
    return type(name, (_Walter,), attrs)


VARIANTS = tuple(_variant(stem, fresnel) for stem in SHAPES for fresnel in FRESNEL_PARAMS)
globals().update({cls.__name__: cls for cls in VARIANTS})  # importable by name (pickling)
