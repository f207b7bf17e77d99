"""Anisotropic microfacet reflection: Walter 2007's BRDF with anisotropic D and Heitz 2014's Smith G.

References
----------
B. Walter, S. R. Marschner, H. Li, K. E. Torrance, "Microfacet Models for Refraction through
Rough Surfaces", EGSR 2007: eq. (20) f = F D G / (4 |i.n| |o.n|), eq. (23) G = G1(i) G1(o), the
rational Smith-Beckmann G1 eq. (27).
E. Heitz, "Understanding the Masking-Shadowing Function in Microfacet-Based BRDFs", JCGT 3(2),
2014, Sec. 5: the anisotropic Beckmann and GGX distributions, and Smith's Lambda of an
anisotropic surface, which is the isotropic Lambda at the roughness projected on the
direction's azimuth, alpha_o^2 = cos^2(phi_o) alpha_u^2 + sin^2(phi_o) alpha_v^2.
Mitsuba 3: ``include/mitsuba/render/microfacet.h`` (``eval`` with ``alpha_u``, ``alpha_v``;
``smith_g1`` with the projected roughness), ``src/bsdfs/roughconductor.cpp``.

    f = kd / pi + ks F(wi.H) D(H) G1(wi) G1(wo) / (4 cos theta_i cos theta_o)

    D_beckmann = exp(-tan^2 theta_h (cos^2 phi_h / au^2 + sin^2 phi_h / av^2)) / (pi au av cos^4 theta_h)
    D_ggx      = 1 / (pi au av cos^4 theta_h (1 + tan^2 theta_h (cos^2 phi_h / au^2 + sin^2 phi_h / av^2))^2)

with every azimuth measured in the model's tangent frame, turned by ``rotation`` about +z from the
tangent +x (:mod:`brdfdb.models.tangent`). D is normalised (int D cos theta_h d omega = 1), so
with ks = 1, kd = 0 and F = 1 the directional albedo is at most 1 (Walter 2007 normalisation; the
Cook-Torrance 1982 form is 4 times larger). alpha_u = alpha_v reduces each variant to its
isotropic twin in ``walter2007``. Masking as in Mitsuba 3: exact Smith for GGX, Walter's rational
G1 (eq. 27) for Beckmann.

(alpha_u, alpha_v, r) and (alpha_v, alpha_u, r + pi/2) are the same BRDF; the fit's rotation is
searched over the whole [0, pi] and lands on one of the two
(:func:`brdfdb.models.tangent.canonical_rotation` maps it to r in [0, pi/2)).

Variants: ``{ggx, beckmann}_{conductor, schlick}``; the first, ``heitz2014:ggx_conductor``, is
the default.

Parameters
----------
========  ====  ==========  =======  ==========================================================
name      unit  bounds      default  guide
========  ====  ==========  =======  ==========================================================
kd        1     [0, 1]      0        per channel, linear: optional Lambertian albedo
ks        1     [0, 1]      1        per channel, linear: Mitsuba ``specular_reflectance``
alpha_u   1     [1e-4, 1]   0.1      shared, log: roughness along the model's u axis
                                     (Mitsuba ``alpha_u``)
alpha_v   1     [1e-4, 1]   0.1      shared, log: roughness along v (Mitsuba ``alpha_v``)
rotation  rad   [0, pi]     0        shared: the u axis's angle from the tangent +x
eta       1     [0.01, 10]  1.5      ``conductor``, per channel: real index (Mitsuba ``eta``)
kappa     1     [0, 20]     0        ``conductor``, per channel: extinction (Mitsuba ``k``)
F0        1     [0, 1]      0.04     ``schlick``, per channel: reflectance at normal incidence
========  ====  ==========  =======  ==========================================================
"""

from __future__ import annotations

from typing import ClassVar

import mpmath
from numpy.typing import ArrayLike

from brdfdb.models.base import Geometry, ParamValues
from brdfdb.models.channel_values import shared
from brdfdb.models.distributions import ANISOTROPIC_DISTRIBUTIONS
from brdfdb.models.masking import smith_g1_anisotropic
from brdfdb.models.microfacet import ETA_CONDUCTOR, F0, KAPPA, KD, KS, MicrofacetGeometry, MicrofacetModel
from brdfdb.models.reference import MpGeometry, anisotropic_d_mp, anisotropic_g1_mp, rotated_mp
from brdfdb.models.tangent import ALPHA_U, ALPHA_V, ROTATION, AnisotropicMicrofacetGeometry
from brdfdb.safemath import FloatArray


class _Anisotropic(MicrofacetModel):
    name = "heitz2014"
    category = "renderer"
    reference = ("Walter et al., EGSR 2007, eq. (20), (23); anisotropic D and Smith G1 at the projected "
                 "roughness, Heitz, JCGT 3(2) 2014, Sec. 5")
    normalization = "walter2007"
    ks_to_walter = 1.0
    isotropic = False
    g1: ClassVar[str]  # the Smith G1 form (brdfdb.models.masking.SMITH_G1)

    def prepare(self, wi: ArrayLike, wo: ArrayLike) -> AnisotropicMicrofacetGeometry:
        return AnisotropicMicrofacetGeometry(wi, wo)

    def _geom(self, geom: Geometry) -> AnisotropicMicrofacetGeometry:
        if isinstance(geom, AnisotropicMicrofacetGeometry):
            return geom
        return AnisotropicMicrofacetGeometry(geom.wi, geom.wo)

    def specular(self, params: ParamValues, geom: MicrofacetGeometry) -> FloatArray:
        g = self._geom(geom)
        au, av, rot = shared(params, "alpha_u"), shared(params, "alpha_v"), shared(params, "rotation")
        spec = ANISOTROPIC_DISTRIBUTIONS[self.distribution](*g.half_slopes(rot), au, av)
        for side in "io":  # G1 once per distinct direction of each side
            spec *= g.expand(side, smith_g1_anisotropic(self.g1, *g.direction_slopes(side, rot), au, av))
        spec *= g.inv_4cc
        return spec

    def specular_mp(self, params: ParamValues, geo: MpGeometry) -> mpmath.mpf:
        au, av, rot = shared(params, "alpha_u"), shared(params, "alpha_v"), shared(params, "rotation")
        wi, wo = rotated_mp(geo.wi, rot), rotated_mp(geo.wo, rot)
        h = [a + b for a, b in zip(wi, wo, strict=True)]
        d = anisotropic_d_mp(self.distribution, h, au, av)
        g = anisotropic_g1_mp(self.g1, wi, au, av) * anisotropic_g1_mp(self.g1, wo, au, av)
        return d * g / (4 * geo.cos_i * geo.cos_o)


class _Ggx(_Anisotropic):
    """Anisotropic GGX D with exact Smith G1."""

    distribution = "ggx"
    g1 = "ggx"
    masking = "smith"


class _Beckmann(_Anisotropic):
    """Anisotropic Beckmann D with Walter's rational Smith G1, as Mitsuba 3."""

    distribution = "beckmann"
    g1 = "beckmann_rational"
    masking = "smith_rational"


class AnisotropicGgxConductor(_Ggx):
    """Anisotropic GGX D, exact Smith masking, conductor Fresnel (Mitsuba ``roughconductor``)."""

    variant = "ggx_conductor"
    title = "Anisotropic microfacet (GGX D, exact Smith G, conductor Fresnel)"
    fresnel = "conductor"
    params = (KD, KS, ALPHA_U, ALPHA_V, ROTATION, ETA_CONDUCTOR, KAPPA)


class AnisotropicGgxSchlick(_Ggx):
    """Anisotropic GGX D, exact Smith masking, Schlick Fresnel."""

    variant = "ggx_schlick"
    title = "Anisotropic microfacet (GGX D, exact Smith G, Schlick Fresnel)"
    fresnel = "schlick"
    params = (KD, KS, ALPHA_U, ALPHA_V, ROTATION, F0)


class AnisotropicBeckmannConductor(_Beckmann):
    """Anisotropic Beckmann D, rational Smith (Mitsuba) masking, conductor Fresnel."""

    variant = "beckmann_conductor"
    title = "Anisotropic microfacet (Beckmann D, rational Smith (Mitsuba) G, conductor Fresnel)"
    fresnel = "conductor"
    params = (KD, KS, ALPHA_U, ALPHA_V, ROTATION, ETA_CONDUCTOR, KAPPA)


class AnisotropicBeckmannSchlick(_Beckmann):
    """Anisotropic Beckmann D, rational Smith (Mitsuba) masking, Schlick Fresnel."""

    variant = "beckmann_schlick"
    title = "Anisotropic microfacet (Beckmann D, rational Smith (Mitsuba) G, Schlick Fresnel)"
    fresnel = "schlick"
    params = (KD, KS, ALPHA_U, ALPHA_V, ROTATION, F0)


VARIANTS = (
    AnisotropicGgxConductor,
    AnisotropicGgxSchlick,
    AnisotropicBeckmannConductor,
    AnisotropicBeckmannSchlick,
)
