"""Cook-Torrance: a Beckmann or Gaussian microfacet lobe with V-groove masking and Fresnel.

References
----------
R. L. Cook, K. E. Torrance, "A Reflectance Model for Computer Graphics", ACM Transactions on
Graphics 1(1), 1982, pp. 7-24: eq. (the specular term) R_s = F D G / (pi (N.L)(N.V)); D
Beckmann = exp(-(tan a / m)^2) / (m^2 cos^4 a), D Gaussian = c exp(-(a/m)^2); G =
min(1, 2(N.H)(N.V)/(V.H), 2(N.H)(N.L)/(V.H)); F the unpolarised Fresnel reflectance of the
complex index (Sec. 4.1 and appendix).
B. Walter et al., "Microfacet Models for Refraction through Rough Surfaces", EGSR 2007, eq. (20):
the normalised form f = F D G / (4 (N.L)(N.V)) with int D cos(theta_h) d omega = 1.
C. Schlick, Computer Graphics Forum 13(3), 1994, eq. (15) (the ``_schlick`` variants).

Normalisation, side by side (a = theta_h, D_n the normalised D of :mod:`brdfdb.models.distributions`):

=================  ===========================================  ==============================
variant prefix     specular term                                relation
=================  ===========================================  ==============================
(none), published  ks F D_ct G / (pi (N.L)(N.V)),                = 4 x the Walter form
                   D_ct = pi D_n  (int D_ct cos d omega = pi)
``walter_``        ks F D_n G / (4 (N.L)(N.V))                  energy-normalised
=================  ===========================================  ==============================

The published Beckmann D has no pi, so it integrates (times cos a) to pi, not 1; with pi in
the BRDF denominator this makes the published specular term F D_n G / ((N.L)(N.V)), four
times the Walter 2007 term. The published Gaussian's c is left open by the paper; here it is
fixed the same way (c = pi / (pi I(m)) published, 1 / (pi I(m)) ``walter_``, I(m) in closed
form, :func:`brdfdb.models.distributions.gaussian_norm`), so switching D never changes the overall scale. A
fit with the published form therefore gives ks about 1/4 of the ``walter_`` fit's ks.

The diffuse term is kd/pi in both. G is the V-groove (parameter-free) form, not Smith.

Variants: ``{"", "walter_"} + {"beckmann", "gaussian"} + {"", "_schlick"}``, e.g.
``cook_torrance1982:beckmann`` (published, complex-index Fresnel — the default),
``:gaussian_schlick``, ``:walter_beckmann``.

Parameters
----------
=====  ====  ==========  =======  ============================================================
name   unit  bounds      default  guide
=====  ====  ==========  =======  ============================================================
kd     1     [0, 1]      0        per channel, linear: diffuse albedo; 0 metals, 0.05-0.8 paints
ks     1     [0, 1]      1        per channel, linear: weight of the specular term
m      1     [1e-4, 1]   0.1      shared, log: RMS slope; 0.001-0.01 slight imperfection,
                                  0.1-0.3 rough, 0.3-0.7 extremely rough
eta    1     [0.01, 10]  1.5      per channel: real index; 0.05-0.5 Ag/Au/Cu, 1.3-2.5 dielectrics
kappa  1     [0, 20]     0        per channel: extinction; 0 dielectrics, 2-10 metals
F0     1     [0, 1]      0.04     ``_schlick`` only, per channel, replaces eta/kappa:
                                  0.02-0.05 plastics, 0.5-1 metals
=====  ====  ==========  =======  ============================================================
"""

from __future__ import annotations

from typing import ClassVar

import mpmath
import numpy as np

from brdfdb.models.base import Geometry, LinearForm, ParamValues
from brdfdb.models.channel_values import shared
from brdfdb.models.distributions import DISTRIBUTIONS
from brdfdb.models.microfacet import (
    ETA_CONDUCTOR,
    F0,
    KAPPA,
    KD,
    KS,
    M,
    MicrofacetGeometry,
    MicrofacetModel,
    schlick_form,
)
from brdfdb.models.reference import DISTRIBUTIONS_MP, MpGeometry, vgroove_g_mp
from brdfdb.safemath import FloatArray


class _CookTorrance(MicrofacetModel):
    name = "cook_torrance1982"
    category = "simulation"
    reference = "Cook & Torrance, ACM TOG 1(1) 1982, specular term F D G / (pi (N.L)(N.V))"
    masking = "v_groove"
    published: ClassVar[bool]  # True: pi denominator, D_ct = pi D_n; False: Walter 2007 form

    @property
    def _scale(self) -> float:
        # published: F (pi D_n) G / (pi ci co) = F D_n G / (ci co); Walter: F D_n G / (4 ci co)
        return 1.0 if self.published else 0.25

    def specular(self, params: ParamValues, geom: MicrofacetGeometry) -> FloatArray:
        m = shared(params, "m")
        lut = geom.lut_h
        d = lut.expand(DISTRIBUTIONS[self.distribution](lut.values, m))
        spec = d * geom.vgroove_cc
        if not self.published:
            spec *= self._scale
        return spec

    def linear_form(self, geom: Geometry) -> LinearForm | None:
        """Schlick variants: :func:`~brdfdb.models.microfacet.schlick_form` grouped by tan^2 theta_h:
        S = D(tan^2 theta_h; m) G / (pi ci co) (published; / 4 Walter), one non-linear parameter m."""
        if self.fresnel != "schlick":
            return None
        g = self._geom(geom)
        lut = g.lut_h
        dist = DISTRIBUTIONS[self.distribution]

        def shapes(params: ParamValues, q: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
            d = dist(q, shared(params, "m"))
            return 1.0, d, d

        return schlick_form(g, g.vgroove_cc * self._scale, lut.values, lut.inverse, shapes)

    def specular_mp(self, params: ParamValues, geo: MpGeometry) -> mpmath.mpf:
        m = shared(params, "m")
        d_n = DISTRIBUTIONS_MP[self.distribution](geo.tan2_h, m)
        if self.published:
            return mpmath.pi * d_n * vgroove_g_mp(geo) / (mpmath.pi * geo.cos_i * geo.cos_o)
        return d_n * vgroove_g_mp(geo) / (4 * geo.cos_i * geo.cos_o)


class _Published(_CookTorrance):
    """The published form: ks F D_ct G / (pi (N.L)(N.V)), D_ct = pi D_n; 4 x the Walter form."""

    published = True
    normalization = "cook_torrance1982"
    ks_to_walter = 4.0


class _WalterForm(_CookTorrance):
    """The Walter 2007 normalisation: ks F D_n G / (4 (N.L)(N.V))."""

    published = False
    normalization = "walter2007"
    ks_to_walter = 1.0


class CookTorranceBeckmann(_Published):
    """Cook-Torrance 1982, beckmann D, complex-index Fresnel,
    published, pi denominator (see the module table)."""

    variant = "beckmann"
    title = "Cook-Torrance (Beckmann D, V-groove G, complex-index Fresnel; published, pi denominator)"
    distribution = "beckmann"
    fresnel = "conductor"
    params = (KD, KS, M, ETA_CONDUCTOR, KAPPA)


class CookTorranceBeckmannSchlick(_Published):
    """Cook-Torrance 1982, beckmann D, Schlick Fresnel,
    published, pi denominator (see the module table)."""

    variant = "beckmann_schlick"
    title = "Cook-Torrance (Beckmann D, V-groove G, Schlick Fresnel; published, pi denominator)"
    distribution = "beckmann"
    fresnel = "schlick"
    params = (KD, KS, M, F0)


class CookTorranceGaussian(_Published):
    """Cook-Torrance 1982, gaussian D, complex-index Fresnel,
    published, pi denominator (see the module table)."""

    variant = "gaussian"
    title = "Cook-Torrance (Gaussian D, V-groove G, complex-index Fresnel; published, pi denominator)"
    distribution = "gaussian"
    fresnel = "conductor"
    params = (KD, KS, M, ETA_CONDUCTOR, KAPPA)


class CookTorranceGaussianSchlick(_Published):
    """Cook-Torrance 1982, gaussian D, Schlick Fresnel,
    published, pi denominator (see the module table)."""

    variant = "gaussian_schlick"
    title = "Cook-Torrance (Gaussian D, V-groove G, Schlick Fresnel; published, pi denominator)"
    distribution = "gaussian"
    fresnel = "schlick"
    params = (KD, KS, M, F0)


class CookTorranceWalterBeckmann(_WalterForm):
    """Cook-Torrance 1982, beckmann D, complex-index Fresnel,
    Walter 2007 normalisation (see the module table)."""

    variant = "walter_beckmann"
    title = "Cook-Torrance (Beckmann D, V-groove G, complex-index Fresnel; Walter 2007 normalisation)"
    distribution = "beckmann"
    fresnel = "conductor"
    params = (KD, KS, M, ETA_CONDUCTOR, KAPPA)


class CookTorranceWalterBeckmannSchlick(_WalterForm):
    """Cook-Torrance 1982, beckmann D, Schlick Fresnel,
    Walter 2007 normalisation (see the module table)."""

    variant = "walter_beckmann_schlick"
    title = "Cook-Torrance (Beckmann D, V-groove G, Schlick Fresnel; Walter 2007 normalisation)"
    distribution = "beckmann"
    fresnel = "schlick"
    params = (KD, KS, M, F0)


class CookTorranceWalterGaussian(_WalterForm):
    """Cook-Torrance 1982, gaussian D, complex-index Fresnel,
    Walter 2007 normalisation (see the module table)."""

    variant = "walter_gaussian"
    title = "Cook-Torrance (Gaussian D, V-groove G, complex-index Fresnel; Walter 2007 normalisation)"
    distribution = "gaussian"
    fresnel = "conductor"
    params = (KD, KS, M, ETA_CONDUCTOR, KAPPA)


class CookTorranceWalterGaussianSchlick(_WalterForm):
    """Cook-Torrance 1982, gaussian D, Schlick Fresnel,
    Walter 2007 normalisation (see the module table)."""

    variant = "walter_gaussian_schlick"
    title = "Cook-Torrance (Gaussian D, V-groove G, Schlick Fresnel; Walter 2007 normalisation)"
    distribution = "gaussian"
    fresnel = "schlick"
    params = (KD, KS, M, F0)


VARIANTS = (
    CookTorranceBeckmann,
    CookTorranceBeckmannSchlick,
    CookTorranceGaussian,
    CookTorranceGaussianSchlick,
    CookTorranceWalterBeckmann,
    CookTorranceWalterBeckmannSchlick,
    CookTorranceWalterGaussian,
    CookTorranceWalterGaussianSchlick,
)
