"""Oren-Nayar rough diffuse reflection (V-cavity facets, each Lambertian), qualitative model.

References
----------
M. Oren, S. K. Nayar, "Generalization of Lambert's Reflectance Model", SIGGRAPH 1994, eq. (30),
the qualitative model:

    f = kd / pi (A + B max(0, cos(phi_i - phi_o)) sin(alpha) tan(beta)),
    A = 1 - 0.5 sigma^2 / (sigma^2 + 0.33),   B = 0.45 sigma^2 / (sigma^2 + 0.09),

alpha = max(theta_i, theta_o), beta = min(theta_i, theta_o), sigma the standard deviation of the
facet slope angle (radians). Since sin(alpha) sin(beta) = sin(theta_i) sin(theta_o), the
angular term is max(0, x_i x_o + y_i y_o) / max(cos theta_i, cos theta_o): written so, it needs
no angles and no azimuth (undefined at the normal), and is bounded above the shared horizon mask.

Normalisation: ``oren_nayar1994``: kd is the facets' albedo; sigma = 0 is Lambert (kd/pi).
Reciprocal (symmetric in wi and wo) and isotropic. The qualitative model drops the full model's
C3 term and interreflections (their eq. 29 and Sec. 4.4).

Parameters
----------
=====  ====  ========  =======  ==============================================================
name   unit  bounds    default  guide
=====  ====  ========  =======  ==============================================================
kd     1     [0, 1]    0.5      per channel, linear: facet albedo (see lambert1760)
sigma  rad   [0, 1]    0.3      shared: facet slope spread; 0 Lambert, 0.2-0.4 plaster and
                                clay, 0.5 and above very rough (sand, the moon)
=====  ====  ========  =======  ==============================================================
"""

from __future__ import annotations

from collections.abc import Sequence

import mpmath
import numpy as np

from brdfdb.models.base import Geometry, Model, Param, ParamValues
from brdfdb.models.channel_values import shared
from brdfdb.models.diffuse import KD
from brdfdb.models.reference import above_horizon_mp, channels_mp, vector_mp
from brdfdb.safemath import FloatArray

SIGMA = Param(name="sigma", unit="rad", lower=0.0, upper=1.0, default=0.3, per_channel=False,
              log_scale=False, linear=False,
              guide="facet slope spread (rad): 0 Lambert, 0.2-0.4 plaster/clay, 0.5+ very rough")


def coefficients(sigma: float) -> tuple[float, float]:
    """(A, B) of Oren & Nayar 1994 eq. (30)."""
    s2 = sigma * sigma
    return 1.0 - 0.5 * s2 / (s2 + 0.33), 0.45 * s2 / (s2 + 0.09)


class OrenNayar(Model):
    """Oren-Nayar 1994 qualitative model, eq. (30)."""

    name = "oren_nayar1994"
    variant = "qualitative"
    title = "Oren-Nayar (rough diffuse, qualitative model)"
    category = "simulation"
    reference = "Oren & Nayar, SIGGRAPH 1994, eq. (30): kd/pi (A + B max(0, cos dphi) sin alpha tan beta)"
    normalization = "oren_nayar1994"
    params = (KD, SIGMA)

    def angular(self, geom: Geometry) -> FloatArray:
        """max(0, cos dphi) sin(alpha) tan(beta) = max(0, x_i x_o + y_i y_o) / max(cos_i, cos_o)."""
        dot = geom.wi[:, 0] * geom.wo[:, 0] + geom.wi[:, 1] * geom.wo[:, 1]
        den = np.where(geom.mask, np.maximum(geom.cos_i, geom.cos_o), 1.0)
        return np.where(geom.mask, np.maximum(dot, 0.0) / den, 0.0)

    def lobes(self, params: ParamValues, geom: Geometry) -> dict[str | None, FloatArray]:
        a, b = coefficients(shared(params, "sigma"))
        basis = (a * geom.mask + b * self.angular(geom)) / np.pi
        return {"kd": basis[:, None]}

    def reference_mp(self, params: ParamValues, wi: Sequence[float], wo: Sequence[float]) -> list:
        """Eq. (30) with the angles themselves (acos, atan2), in mpmath."""
        count, ch = channels_mp(params, ["kd"])
        if not above_horizon_mp(wi, wo):
            return [mpmath.mpf(0)] * count
        s = mpmath.mpf(shared(params, "sigma"))
        a_coef = 1 - s**2 / (2 * (s**2 + mpmath.mpf("0.33")))
        b_coef = mpmath.mpf("0.45") * s**2 / (s**2 + mpmath.mpf("0.09"))
        u, v = vector_mp(wi), vector_mp(wo)
        ti = mpmath.acos(u[2] / mpmath.sqrt(sum(x * x for x in u)))
        to = mpmath.acos(v[2] / mpmath.sqrt(sum(x * x for x in v)))
        term = mpmath.mpf(0)
        if u[0] ** 2 + u[1] ** 2 > 0 and v[0] ** 2 + v[1] ** 2 > 0:
            dphi = mpmath.atan2(u[1], u[0]) - mpmath.atan2(v[1], v[0])
            term = max(mpmath.cos(dphi), 0) * mpmath.sin(max(ti, to)) * mpmath.tan(min(ti, to))
        return [kd / mpmath.pi * (a_coef + b_coef * term) for kd in ch["kd"]]


VARIANTS = (OrenNayar,)
