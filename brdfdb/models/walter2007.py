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
from brdfdb.models.channel_values import shared
from brdfdb.models.distributions import DISTRIBUTIONS
from brdfdb.models.masking import SMITH_G1
from brdfdb.models.microfacet import (
    ETA_CONDUCTOR,
    ETA_DIELECTRIC,
    F0,
    KAPPA,
    KD,
    KS,
    M,
    MicrofacetGeometry,
    MicrofacetModel,
)
from brdfdb.models.reference import DISTRIBUTIONS_MP, SMITH_G1_MP, MpGeometry
from brdfdb.safemath import FloatArray


class _Walter(MicrofacetModel):
    name = "walter2007"
    category = "renderer"
    reference = "Walter et al., EGSR 2007, eq. (20) f = F D G / (4 cos_i cos_o), G = G1 G1 (eq. 23)"
    normalization = "walter2007"
    ks_to_walter = 1.0
    g1: ClassVar[str]  # the Smith G1 form (brdfdb.models.masking.SMITH_G1)

    def specular(self, params: ParamValues, geom: MicrofacetGeometry) -> FloatArray:
        m = shared(params, "m")
        g1, arg = SMITH_G1[self.g1]
        lut_h, lut_i, lut_o = geom.lut_h, geom.smith_arg(arg, "i"), geom.smith_arg(arg, "o")
        spec = lut_h.expand(DISTRIBUTIONS[self.distribution](lut_h.values, m))
        spec *= lut_i.expand(g1(lut_i.values, m))
        spec *= lut_o.expand(g1(lut_o.values, m))
        spec *= geom.inv_4cc
        return spec

    def specular_mp(self, params: ParamValues, geo: MpGeometry) -> mpmath.mpf:
        m = shared(params, "m")
        g1 = SMITH_G1_MP[self.g1]
        d = DISTRIBUTIONS_MP[self.distribution](geo.tan2_h, m)
        return d * g1(geo.tan2_i, m) * g1(geo.tan2_o, m) / (4 * geo.cos_i * geo.cos_o)


class _Ggx(_Walter):
    """GGX D with exact Smith G1 (Walter 2007 eq. 33, 34)."""

    distribution = "ggx"
    g1 = "ggx"
    masking = "smith"


class _Beckmann(_Walter):
    """Beckmann D with Walter's rational Smith G1 (eq. 25, 27), as Mitsuba 3."""

    distribution = "beckmann"
    g1 = "beckmann_rational"
    masking = "smith_rational"


class _BeckmannExact(_Walter):
    """Beckmann D with the exact erf Smith G1 (eq. 25)."""

    distribution = "beckmann"
    g1 = "beckmann"
    masking = "smith"


class WalterGgxConductor(_Ggx):
    """Walter 2007, ggx D with exact Smith masking and conductor Fresnel."""

    variant = "ggx_conductor"
    title = "Walter 2007 microfacet (GGX D, exact Smith G, conductor Fresnel)"
    fresnel = "conductor"
    params = (KD, KS, M, ETA_CONDUCTOR, KAPPA)


class WalterGgxSchlick(_Ggx):
    """Walter 2007, ggx D with exact Smith masking and schlick Fresnel."""

    variant = "ggx_schlick"
    title = "Walter 2007 microfacet (GGX D, exact Smith G, schlick Fresnel)"
    fresnel = "schlick"
    params = (KD, KS, M, F0)


class WalterGgxDielectric(_Ggx):
    """Walter 2007, ggx D with exact Smith masking and dielectric Fresnel."""

    variant = "ggx_dielectric"
    title = "Walter 2007 microfacet (GGX D, exact Smith G, dielectric Fresnel)"
    fresnel = "dielectric"
    params = (KD, KS, M, ETA_DIELECTRIC)


class WalterBeckmannConductor(_Beckmann):
    """Walter 2007, beckmann D with rational Smith (Mitsuba) masking and conductor Fresnel."""

    variant = "beckmann_conductor"
    title = "Walter 2007 microfacet (Beckmann D, rational Smith (Mitsuba) G, conductor Fresnel)"
    fresnel = "conductor"
    params = (KD, KS, M, ETA_CONDUCTOR, KAPPA)


class WalterBeckmannSchlick(_Beckmann):
    """Walter 2007, beckmann D with rational Smith (Mitsuba) masking and schlick Fresnel."""

    variant = "beckmann_schlick"
    title = "Walter 2007 microfacet (Beckmann D, rational Smith (Mitsuba) G, schlick Fresnel)"
    fresnel = "schlick"
    params = (KD, KS, M, F0)


class WalterBeckmannDielectric(_Beckmann):
    """Walter 2007, beckmann D with rational Smith (Mitsuba) masking and dielectric Fresnel."""

    variant = "beckmann_dielectric"
    title = "Walter 2007 microfacet (Beckmann D, rational Smith (Mitsuba) G, dielectric Fresnel)"
    fresnel = "dielectric"
    params = (KD, KS, M, ETA_DIELECTRIC)


class WalterBeckmannExactConductor(_BeckmannExact):
    """Walter 2007, beckmann D with exact erf Smith masking and conductor Fresnel."""

    variant = "beckmann_exact_conductor"
    title = "Walter 2007 microfacet (Beckmann D, exact erf Smith G, conductor Fresnel)"
    fresnel = "conductor"
    params = (KD, KS, M, ETA_CONDUCTOR, KAPPA)


class WalterBeckmannExactSchlick(_BeckmannExact):
    """Walter 2007, beckmann D with exact erf Smith masking and schlick Fresnel."""

    variant = "beckmann_exact_schlick"
    title = "Walter 2007 microfacet (Beckmann D, exact erf Smith G, schlick Fresnel)"
    fresnel = "schlick"
    params = (KD, KS, M, F0)


class WalterBeckmannExactDielectric(_BeckmannExact):
    """Walter 2007, beckmann D with exact erf Smith masking and dielectric Fresnel."""

    variant = "beckmann_exact_dielectric"
    title = "Walter 2007 microfacet (Beckmann D, exact erf Smith G, dielectric Fresnel)"
    fresnel = "dielectric"
    params = (KD, KS, M, ETA_DIELECTRIC)


VARIANTS = (
    WalterGgxConductor,
    WalterGgxSchlick,
    WalterGgxDielectric,
    WalterBeckmannConductor,
    WalterBeckmannSchlick,
    WalterBeckmannDielectric,
    WalterBeckmannExactConductor,
    WalterBeckmannExactSchlick,
    WalterBeckmannExactDielectric,
)
