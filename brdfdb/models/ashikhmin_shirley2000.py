"""Ashikhmin-Shirley's anisotropic Phong model (heuristic, energy-bounded), isotropic and anisotropic.

References
----------
M. Ashikhmin, P. Shirley, "An Anisotropic Phong BRDF Model", Journal of Graphics Tools 5(2),
2000, eq. (4), the specular term,

    f_s = sqrt((n_u + 1)(n_v + 1)) / (8 pi) (n.h)^((n_u (h.u)^2 + n_v (h.v)^2) / (1 - (n.h)^2))
          / ((h.k) max(cos theta_i, cos theta_o)) F(k.h),   F = Rs + (1 - Rs)(1 - k.h)^5,

and eq. (5), the diffuse term (it takes the energy the coating's Fresnel leaves),

    f_d = 28 Rd / (23 pi) (1 - Rs) (1 - (1 - cos theta_i / 2)^5) (1 - (1 - cos theta_o / 2)^5),

with h the normalised half vector, k either direction (k.h = cos theta_d) and u, v the model's
tangent axes, turned by ``rotation`` from the tangent +x (:mod:`brdfdb.models.tangent`).
C. Schlick, CGF 13(3) 1994, eq. (15): the Fresnel form.

Evaluation: the lobe is exp(-(n_u s_u^2 + n_v s_v^2) log1p(t) / (2 t)) with s the half vector's
slopes and t = s_u^2 + s_v^2 = tan^2 theta_h (the power of cos theta_h = (1 + t)^(-1/2), and
log1p(t)/t -> 1 at the normal, where the lobe is 1); 1 - (1 - x)^5 is x (5 - 10x + 10x^2 - 5x^3
+ x^4), free of cancellation at grazing angles; (1 - k.h) is formed without cancellation
(:attr:`brdfdb.models.microfacet.MicrofacetGeometry.one_minus_cos_d`).

Normalisation: ``ashikhmin_shirley2000``: Rs and Rd are reflectances; the specular term alone
has albedo at most 1 (tested by Monte Carlo here) and the diffuse term scales with 1 - Rs.
Fitting: Rd is solved in closed form; Rs enters both F and the (1 - Rs) of the diffuse term, so
it is searched (per channel) with the exponents.

Variants: ``isotropic`` (n), ``anisotropic`` (n_u, n_v, rotation).

Parameters
----------
========  ====  =========  =======  ===========================================================
name      unit  bounds     default  guide
========  ====  =========  =======  ===========================================================
Rd        1     [0, 1]     0.5      per channel, linear: diffuse reflectance under the coating
Rs        1     [0, 1]     0.05     per channel: specular reflectance at normal incidence
n         1     [0, 1e6]   100      ``isotropic``, shared, log: Phong-like exponent; 10 broad,
                                    100-1000 glossy, 1e4 near mirror
n_u, n_v  1     [0, 1e6]   100      ``anisotropic``, shared, log: exponents along u and v
rotation  rad   [0, pi]    0        ``anisotropic``, shared: the u axis's angle from the tangent +x
========  ====  =========  =======  ===========================================================
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import mpmath
import numpy as np
from numpy.typing import ArrayLike

from brdfdb.models.base import Geometry, Model, Param, ParamValues
from brdfdb.models.channel_values import per_channel, shared
from brdfdb.models.cosine_lobe import N_EXPONENT
from brdfdb.models.diffuse import KD
from brdfdb.models.reference import above_horizon_mp, channels_mp, rotated_mp, vector_mp
from brdfdb.models.tangent import ROTATION, AnisotropicMicrofacetGeometry
from brdfdb.safemath import FloatArray

RD = replace(KD, name="Rd", guide="diffuse reflectance under the coating (A-S eq. 5)")
RS = Param(name="Rs", unit="1", lower=0.0, upper=1.0, default=0.05, per_channel=True, log_scale=False,
           linear=False, guide="specular reflectance at normal incidence: 0.02-0.05 plastics, 0.5-1 metals")
N_ISO = replace(N_EXPONENT, default=100.0)
N_U = replace(N_EXPONENT, name="n_u", default=100.0, guide="exponent along u: 10 broad, 1e4 near mirror")
N_V = replace(N_EXPONENT, name="n_v", default=100.0, guide="exponent along v: 10 broad, 1e4 near mirror")
#: 28 / (23 pi): the diffuse term's normalisation (A-S eq. 5).
DIFFUSE_NORM = 28.0 / (23.0 * np.pi)


def _geom(geom: Geometry) -> AnisotropicMicrofacetGeometry:
    if isinstance(geom, AnisotropicMicrofacetGeometry):
        return geom
    return AnisotropicMicrofacetGeometry(geom.wi, geom.wo)


def one_minus_fifth(x: FloatArray) -> FloatArray:
    """1 - (1 - x)^5 as x (5 - 10x + 10x^2 - 5x^3 + x^4), for x = cos(theta) / 2 in [0, 1/2]."""
    return x * (5.0 + x * (-10.0 + x * (10.0 + x * (-5.0 + x))))


class _AshikhminShirley(Model):
    name = "ashikhmin_shirley2000"
    category = "heuristic"
    reference = ("Ashikhmin & Shirley, JGT 5(2) 2000, eq. (4) specular and eq. (5) diffuse; Schlick "
                 "1994 eq. (15) Fresnel")
    normalization = "ashikhmin_shirley2000"
    specular_lobe = "anisotropic_phong"

    def prepare(self, wi: ArrayLike, wo: ArrayLike) -> AnisotropicMicrofacetGeometry:
        return AnisotropicMicrofacetGeometry(wi, wo)

    def exponents(self, params: ParamValues) -> tuple[float, float, float]:
        """(n_u, n_v, rotation)."""
        raise NotImplementedError

    def specular(self, params: ParamValues, g: AnisotropicMicrofacetGeometry) -> FloatArray:
        """f_s / F: the channel-free part of eq. (4), (N,), 0 where masked."""
        nu, nv, rot = self.exponents(params)
        su, sv = g.half_slopes(rot)
        t = su * su + sv * sv
        ratio = np.where(t > 0.0, np.log1p(t) / np.where(t > 0.0, t, 1.0), 1.0)
        with np.errstate(under="ignore"):
            lobe = np.exp(-0.5 * (nu * su * su + nv * sv * sv) * ratio)
        den = np.where(g.mask, g.cos_d_valid * np.maximum(g.cos_i, g.cos_o), 1.0)
        norm = np.sqrt((nu + 1.0) * (nv + 1.0)) / (8.0 * np.pi)
        return np.where(g.mask, norm * lobe / den, 0.0)

    def diffuse(self, g: AnisotropicMicrofacetGeometry) -> FloatArray:
        """28/(23 pi) (1 - (1 - cos_i/2)^5)(1 - (1 - cos_o/2)^5), (N,), 0 where masked."""
        ci, co = np.where(g.mask, g.cos_i, 0.0), np.where(g.mask, g.cos_o, 0.0)
        return DIFFUSE_NORM * one_minus_fifth(0.5 * ci) * one_minus_fifth(0.5 * co)

    def lobes(self, params: ParamValues, geom: Geometry) -> dict[str | None, FloatArray]:
        g = _geom(geom)
        rs = per_channel(params, "Rs")[:, None]  # (C, 1)
        x5 = g.one_minus_cos_d**5
        fresnel = rs + (1.0 - rs) * x5[None, :]  # (C, N)
        return {"Rd": (self.diffuse(g)[None, :] * (1.0 - rs)).T, None: (fresnel * self.specular(params, g)).T}

    def reference_mp(self, params: ParamValues, wi: Sequence[float], wo: Sequence[float]) -> list:
        """Eq. (4) + (5) with the normalised half vector and its azimuth, in mpmath."""
        count, ch = channels_mp(params, ["Rd", "Rs"])
        if not above_horizon_mp(wi, wo):
            return [mpmath.mpf(0)] * count
        nu, nv, rot = (mpmath.mpf(v) for v in self.exponents(params))
        a, b = rotated_mp(vector_mp(wi), float(rot)), rotated_mp(vector_mp(wo), float(rot))
        h = [x + y for x, y in zip(a, b, strict=True)]
        norm = mpmath.sqrt(sum(v * v for v in h))
        hu, hv, hz = (v / norm for v in h)
        sin2 = hu**2 + hv**2
        power = (nu * hu**2 + nv * hv**2) / sin2 if sin2 > 0 else mpmath.mpf(0)
        k_h = sum(x * y for x, y in zip(a, (hu, hv, hz), strict=True))
        spec = (mpmath.sqrt((nu + 1) * (nv + 1)) / (8 * mpmath.pi) * mpmath.power(hz, power)
                / (k_h * max(a[2], b[2])))
        x = sum((p - q) ** 2 for p, q in zip(a, b, strict=True)) / (2 * (2 + norm))  # 1 - k.h
        diff = (28 / (23 * mpmath.pi) * (1 - (1 - a[2] / 2) ** 5) * (1 - (1 - b[2] / 2) ** 5))
        return [ch["Rd"][c] * (1 - ch["Rs"][c]) * diff + (ch["Rs"][c] + (1 - ch["Rs"][c]) * x**5) * spec
                for c in range(count)]


class AshikhminShirleyIsotropic(_AshikhminShirley):
    """Ashikhmin-Shirley 2000 with n_u = n_v = n."""

    variant = "isotropic"
    title = "Ashikhmin-Shirley (anisotropic Phong), isotropic"
    params = (RD, RS, N_ISO)

    def exponents(self, params: ParamValues) -> tuple[float, float, float]:
        n = shared(params, "n")
        return n, n, 0.0


class AshikhminShirleyAnisotropic(_AshikhminShirley):
    """Ashikhmin-Shirley 2000 with two exponents and a fitted tangent rotation."""

    variant = "anisotropic"
    title = "Ashikhmin-Shirley (anisotropic Phong), anisotropic"
    params = (RD, RS, N_U, N_V, ROTATION)
    isotropic = False

    def exponents(self, params: ParamValues) -> tuple[float, float, float]:
        return shared(params, "n_u"), shared(params, "n_v"), shared(params, "rotation")


VARIANTS = (AshikhminShirleyIsotropic, AshikhminShirleyAnisotropic)
