"""Lambert's ideal diffuse reflector (simplistic).

References
----------
J. H. Lambert, *Photometria, sive de mensura et gradibus luminis, colorum et umbrae*, 1760,
the cosine law. As a BRDF: f = kd / pi, constant over both hemispheres, so that the directional
albedo (integral of f cos(theta_o) over the hemisphere) equals kd exactly (Nicodemus et al.,
NBS Monograph 160, 1977).

Normalisation: energy-normalised by construction; kd is the albedo.

Parameters
----------
========  =====  ======  =======  ============================================================
name      unit   bounds  default  guide
========  =====  ======  =======  ============================================================
kd        1      [0, 1]  0.5      per channel, linear; albedo: 0.02-0.05 coal/black paint,
                                  0.2-0.4 most paints and fabrics, 0.8-0.95 fresh snow, Spectralon
========  =====  ======  =======  ============================================================
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import mpmath
import numpy as np

from brdfdb.models.base import Geometry, LinearForm, Model, Param, ParamValues, plain_coefficients
from brdfdb.safemath import COS_EPSILON, FloatArray

KD = Param(
    name="kd", unit="1", lower=0.0, upper=1.0, default=0.5, per_channel=True, log_scale=False,
    linear=True, guide="diffuse albedo: 0.02-0.05 black paint, 0.2-0.4 paints, 0.8-0.95 snow/Spectralon",
)


def diffuse_basis(geom: Geometry) -> FloatArray:
    """1/pi above the horizon and 0 below it, shaped (N, 1): the basis kd multiplies."""
    return np.where(geom.mask, 1.0 / np.pi, 0.0)[:, None]


class Lambert(Model):
    """f = kd / pi (Lambert 1760); kd per channel is the directional albedo."""

    name = "lambert1760"
    variant = "default"
    title = "Lambert (ideal diffuse)"
    category = "simplistic"
    reference = "Lambert, Photometria (1760); BRDF f = kd/pi"
    params = (KD,)
    diffuse_only: ClassVar[bool] = True  # no specular term (exporters write it as a plain diffuse)

    def lobes(self, params: ParamValues, geom: Geometry) -> dict[str | None, FloatArray]:
        return {"kd": diffuse_basis(geom)}

    def linear_form(self, geom: Geometry) -> LinearForm:
        """f = kd (mask / pi): one constant shape, all pairs in one group."""
        to_params, coefficients = plain_coefficients(("kd",))
        return LinearForm(names=("kd",), replaces=("kd",), lower=(KD.lower,), upper=(KD.upper,),
                          q=np.zeros(1), inverse=np.zeros(geom.n, dtype=np.intp), h=diffuse_basis(geom),
                          shapes=lambda params, q: (1.0,), to_params=to_params,
                          coefficients=coefficients)

    def eval_prepared(self, params: ParamValues, geom: Geometry) -> FloatArray:
        """kd/pi above the horizon: one (N, C) pass."""
        kd = np.atleast_1d(np.asarray(params["kd"], dtype=np.float64)).reshape(-1)
        return np.where(geom.mask[:, None], kd / np.pi, 0.0)


VARIANTS = (Lambert,)


# ----------------------------------------------------------------------------------------
# High-precision reference (hook read by brdfdb.stability): 50-digit mpmath, same inputs.


def channels_mp(params: ParamValues, names: Sequence[str]) -> tuple[int, dict[str, list]]:
    """Per-channel parameter values as mpf lists broadcast to the common channel count."""
    values = {k: [mpmath.mpf(float(v)) for v in np.atleast_1d(np.asarray(params[k], np.float64))]
              for k in names}
    count = max(len(v) for v in values.values())
    return count, {k: (v * count if len(v) == 1 else v) for k, v in values.items()}


def above_horizon_mp(wi: Sequence[float], wo: Sequence[float]) -> bool:
    """The shared horizon mask on the exact float inputs."""
    return float(wi[2]) > COS_EPSILON and float(wo[2]) > COS_EPSILON


def reference_mp(params: ParamValues, wi: Sequence[float], wo: Sequence[float]) -> list:
    """kd / pi per channel at the working precision of mpmath (the caller sets 50 digits)."""
    count, ch = channels_mp(params, ["kd"])
    if not above_horizon_mp(wi, wo):
        return [mpmath.mpf(0)] * count
    return [kd / mpmath.pi for kd in ch["kd"]]
