"""50-digit mpmath references of the models' pieces (read by :mod:`brdfdb.stability` and the tests).

Each reference takes the exact float64 inputs the float model sees (``mpmath.mpf(float(x))``, no
renormalisation), applies the same shared horizon mask and evaluates the textbook form at the
caller's working precision (``mpmath.workdps(50)``). The float code is written for speed and
accuracy (rewritten differences, cached geometry); these are written for plainness, so the two
share only the conventions, not the arithmetic.

References: as in each model module; Fresnel after Born & Wolf, *Principles of Optics*, 7th ed.,
1999, Sec. 1.5.2 and 14.2; Schlick, CGF 13(3) 1994, eq. (15).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import mpmath
import numpy as np

from brdfdb.geometry import above_horizon
from brdfdb.models.base import ParamValues
from brdfdb.models.channel_values import per_channel, shared
from brdfdb.models.distributions import floor_alpha
from brdfdb.models.masking import RATIONAL_G1_CUTOFF


def channels_mp(params: ParamValues, names: Sequence[str]) -> tuple[int, dict[str, list]]:
    """Per-channel parameters as mpf lists broadcast to the common channel count."""
    values = {k: [mpmath.mpf(float(v)) for v in per_channel(params, k)] for k in names}
    count = max(len(v) for v in values.values())
    return count, {k: (v * count if len(v) == 1 else v) for k, v in values.items()}


def above_horizon_mp(wi: Sequence[float], wo: Sequence[float]) -> bool:
    """The shared horizon mask (:func:`brdfdb.geometry.above_horizon`) on the exact float inputs."""
    return bool(above_horizon(np.asarray(wi, dtype=np.float64), np.asarray(wo, dtype=np.float64)))


def vector_mp(w: Sequence[float]) -> list[mpmath.mpf]:
    return [mpmath.mpf(float(x)) for x in w]


# ---------------------------------------------------------------------------------------------
# Cosine lobes (Phong 1975, Blinn 1977)


def mirror_cosine_mp(wi: Sequence[float], wo: Sequence[float]) -> mpmath.mpf:
    """R.V with R = (-x, -y, z) the mirror of wi."""
    x, y = vector_mp(wi), vector_mp(wo)
    return -x[0] * y[0] - x[1] * y[1] + x[2] * y[2]


def half_cosine_mp(wi: Sequence[float], wo: Sequence[float]) -> mpmath.mpf:
    """N.H with H = (wi + wo) / |wi + wo|; 0 for a zero half vector."""
    h = [a + b for a, b in zip(vector_mp(wi), vector_mp(wo), strict=True)]
    norm = mpmath.sqrt(h[0] ** 2 + h[1] ** 2 + h[2] ** 2)
    return h[2] / norm if norm > 0 else mpmath.mpf(0)


def cosine_lobe_mp(cosine: mpmath.mpf, params: ParamValues, normalized: bool, k: int) -> mpmath.mpf:
    """max(cosine, 0)^n, times (n + k) / (k pi) when normalized (k = 2 Phong, 8 Blinn)."""
    n = mpmath.mpf(shared(params, "n"))
    value = mpmath.power(max(cosine, mpmath.mpf(0)), n)  # mpmath: 0**0 = 1
    return value * (n + k) / (k * mpmath.pi) if normalized else value


# ---------------------------------------------------------------------------------------------
# Microfacet geometry, distributions and masking


@dataclass(frozen=True)
class MpGeometry:
    """Exact (mpmath) geometry of one pair of float directions."""

    cos_i: mpmath.mpf
    cos_o: mpmath.mpf
    cos_h: mpmath.mpf
    cos_d: mpmath.mpf
    tan2_h: mpmath.mpf
    tan2_i: mpmath.mpf
    tan2_o: mpmath.mpf
    one_minus_cos_d: mpmath.mpf
    wi: tuple[mpmath.mpf, ...] = ()  # the exact inputs, for models that need the full vectors
    wo: tuple[mpmath.mpf, ...] = ()

    @classmethod
    def of(cls, wi: Sequence[float], wo: Sequence[float]) -> MpGeometry | None:
        """None below the shared horizon mask."""
        if not above_horizon_mp(wi, wo):
            return None
        a, b = vector_mp(wi), vector_mp(wo)
        h = [x + y for x, y in zip(a, b, strict=True)]
        norm = mpmath.sqrt(h[0] ** 2 + h[1] ** 2 + h[2] ** 2)
        return cls(
            cos_i=a[2], cos_o=b[2], cos_h=h[2] / norm,
            cos_d=(a[0] * h[0] + a[1] * h[1] + a[2] * h[2]) / norm,
            tan2_h=(h[0] ** 2 + h[1] ** 2) / h[2] ** 2,
            tan2_i=(a[0] ** 2 + a[1] ** 2) / a[2] ** 2,
            tan2_o=(b[0] ** 2 + b[1] ** 2) / b[2] ** 2,
            # the float model's unit-vector identity, so both use one definition
            one_minus_cos_d=sum((x - y) ** 2 for x, y in zip(a, b, strict=True)) / (2 * (2 + norm)),
            wi=tuple(a), wo=tuple(b),
        )


def beckmann_d_mp(tan2_h: mpmath.mpf, m: float) -> mpmath.mpf:
    m2 = mpmath.mpf(floor_alpha(m)) ** 2
    return mpmath.exp(-tan2_h / m2) * (1 + tan2_h) ** 2 / (mpmath.pi * m2)


def ggx_d_mp(tan2_h: mpmath.mpf, m: float) -> mpmath.mpf:
    m2 = mpmath.mpf(floor_alpha(m)) ** 2
    cos2 = 1 / (1 + tan2_h)
    return m2 / (mpmath.pi * cos2**2 * (m2 + tan2_h) ** 2)


@lru_cache(maxsize=256)
def _gaussian_norm_mp(m: float, dps: int) -> mpmath.mpf:
    """1 / (2 pi int_0^{pi/2} exp(-(a/m)^2) cos a sin a da), by tanh-sinh quadrature."""
    mm = mpmath.mpf(floor_alpha(m))
    knots = [mpmath.mpf(0)] + [k * mm for k in (1, 3, 6, 10) if k * mm < mpmath.pi / 2] + [mpmath.pi / 2]
    integral = mpmath.quad(lambda a: mpmath.exp(-((a / mm) ** 2)) * mpmath.cos(a) * mpmath.sin(a), knots)
    return 1 / (2 * mpmath.pi * integral)


def gaussian_norm_mp(m: float) -> mpmath.mpf:
    return _gaussian_norm_mp(float(m), mpmath.mp.dps)


def gaussian_d_mp(tan2_h: mpmath.mpf, m: float) -> mpmath.mpf:
    theta = mpmath.atan(mpmath.sqrt(tan2_h))
    return gaussian_norm_mp(m) * mpmath.exp(-((theta / mpmath.mpf(floor_alpha(m))) ** 2))


def smith_g1_beckmann_mp(tan2: mpmath.mpf, m: float) -> mpmath.mpf:
    if tan2 == 0:
        return mpmath.mpf(1)
    a = 1 / (mpmath.mpf(floor_alpha(m)) * mpmath.sqrt(tan2))
    return 2 / (1 + mpmath.erf(a) + mpmath.exp(-a * a) / (a * mpmath.sqrt(mpmath.pi)))


def smith_g1_beckmann_rational_mp(tan2: mpmath.mpf, m: float) -> mpmath.mpf:
    if tan2 == 0:
        return mpmath.mpf(1)
    a = 1 / (mpmath.mpf(floor_alpha(m)) * mpmath.sqrt(tan2))
    if a >= RATIONAL_G1_CUTOFF:
        return mpmath.mpf(1)
    c = [mpmath.mpf(s) for s in ("3.535", "2.181", "2.276", "2.577")]
    return (c[0] * a + c[1] * a * a) / (1 + c[2] * a + c[3] * a * a)


def smith_g1_ggx_mp(tan2: mpmath.mpf, m: float) -> mpmath.mpf:
    return 2 / (1 + mpmath.sqrt(1 + mpmath.mpf(floor_alpha(m)) ** 2 * tan2))


def vgroove_g_mp(geo: MpGeometry) -> mpmath.mpf:
    return min(mpmath.mpf(1), 2 * geo.cos_h * geo.cos_o / geo.cos_d, 2 * geo.cos_h * geo.cos_i / geo.cos_d)


# ---------------------------------------------------------------------------------------------
# Anisotropic pieces (brdfdb.models.tangent): the frame turned by the rotation, in mpmath


def rotated_mp(w: Sequence[mpmath.mpf], rotation: float) -> tuple[mpmath.mpf, mpmath.mpf, mpmath.mpf]:
    """(w_u, w_v, w_z) of w in the frame turned by ``rotation`` about +z."""
    r = mpmath.mpf(float(rotation))
    c, s = mpmath.cos(r), mpmath.sin(r)
    x, y, z = (mpmath.mpf(v) for v in w)
    return c * x + s * y, -s * x + c * y, z


def anisotropic_d_mp(dist: str, h: Sequence[mpmath.mpf], alpha_u: float, alpha_v: float) -> mpmath.mpf:
    """Anisotropic Beckmann or GGX D at the (unnormalised) rotated half vector h, textbook form on
    the normalised h: Beckmann exp(-(hu^2/au^2 + hv^2/av^2)/hz^2) / (pi au av hz^4), GGX
    1 / (pi au av (hu^2/au^2 + hv^2/av^2 + hz^2)^2)."""
    au, av = mpmath.mpf(floor_alpha(alpha_u)), mpmath.mpf(floor_alpha(alpha_v))
    norm = mpmath.sqrt(sum(v * v for v in h))
    hu, hv, hz = (v / norm for v in h)
    if dist == "ggx":
        return 1 / (mpmath.pi * au * av * ((hu / au) ** 2 + (hv / av) ** 2 + hz**2) ** 2)
    return mpmath.exp(-((hu / au) ** 2 + (hv / av) ** 2) / hz**2) / (mpmath.pi * au * av * hz**4)


def anisotropic_g1_mp(form: str, w: Sequence[mpmath.mpf], alpha_u: float, alpha_v: float) -> mpmath.mpf:
    """Smith G1 of the rotated direction w at its projected roughness alpha_o: tan^2 of the
    direction times alpha_o^2 = (cos^2 phi au^2 + sin^2 phi av^2), into the isotropic G1 at m = 1."""
    au, av = mpmath.mpf(floor_alpha(alpha_u)), mpmath.mpf(floor_alpha(alpha_v))
    wu, wv, wz = w
    sin2 = wu**2 + wv**2
    if sin2 == 0:
        return mpmath.mpf(1)
    alpha2 = (wu**2 * au**2 + wv**2 * av**2) / sin2
    return SMITH_G1_MP[form](alpha2 * sin2 / wz**2, 1.0)


DISTRIBUTIONS_MP = {"beckmann": beckmann_d_mp, "ggx": ggx_d_mp, "gaussian": gaussian_d_mp}
SMITH_G1_MP = {
    "beckmann": smith_g1_beckmann_mp,
    "beckmann_rational": smith_g1_beckmann_rational_mp,
    "ggx": smith_g1_ggx_mp,
}


# ---------------------------------------------------------------------------------------------
# Fresnel (textbook forms)


def fresnel_conductor_mp(cos_theta: mpmath.mpf, eta: mpmath.mpf, kappa: mpmath.mpf) -> mpmath.mpf:
    """Textbook (R_s + R_p)/2 with complex index, u = sqrt(n^2 - sin^2 theta) (Born & Wolf)."""
    c = min(max(mpmath.mpf(cos_theta), mpmath.mpf(0)), mpmath.mpf(1))
    n = mpmath.mpc(eta, kappa)
    if n == 1:
        return mpmath.mpf(0)
    u = mpmath.sqrt(n * n - (1 - c * c))
    r_s = abs((c - u) / (c + u)) ** 2
    r_p = abs((n * n * c - u) / (n * n * c + u)) ** 2
    return (r_s + r_p) / 2


def fresnel_schlick_mp(one_minus_cos: mpmath.mpf, f0: mpmath.mpf) -> mpmath.mpf:
    """Schlick (1994) eq. (15), taking 1 - cos theta."""
    x = min(max(mpmath.mpf(one_minus_cos), mpmath.mpf(0)), mpmath.mpf(1))
    return f0 + (1 - f0) * x**5


def reflectance_mp(form: str, geo: MpGeometry, eta: mpmath.mpf = 1, kappa: mpmath.mpf = 0,
                   f0: mpmath.mpf = 0) -> mpmath.mpf:
    """F of one of the Fresnel forms at the pair's cos(theta_d) (the twin of
    :func:`brdfdb.models.fresnel.reflectance`; a dielectric is a conductor with kappa = 0)."""
    if form == "conductor":
        return fresnel_conductor_mp(geo.cos_d, eta, kappa)
    if form == "dielectric":
        return fresnel_conductor_mp(geo.cos_d, mpmath.mpf(eta), 0)
    if form == "schlick":
        return fresnel_schlick_mp(geo.one_minus_cos_d, f0)
    return mpmath.mpf(1)
