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

import mpmath
import numpy as np

from brdfdb.models.base import Geometry, LinearForm, Model, ParamValues, plain_coefficients
from brdfdb.models.channel_values import per_channel
from brdfdb.models.diffuse import KD
from brdfdb.models.reference import above_horizon_mp, channels_mp
from brdfdb.safemath import FloatArray


class Lambert(Model):
    """f = kd / pi (Lambert 1760); kd per channel is the directional albedo."""

    name = "lambert1760"
    variant = "default"
    title = "Lambert (ideal diffuse)"
    category = "simplistic"
    reference = "Lambert, Photometria (1760); BRDF f = kd/pi"
    normalization = "albedo"
    params = (KD,)

    def lobes(self, params: ParamValues, geom: Geometry) -> dict[str | None, FloatArray]:
        return {"kd": geom.diffuse_basis}

    def linear_form(self, geom: Geometry) -> LinearForm:
        """f = kd (mask / pi): one constant shape, all pairs in one group."""
        to_params, coefficients = plain_coefficients(("kd",))
        return LinearForm(names=("kd",), replaces=("kd",), lower=(KD.lower,), upper=(KD.upper,),
                          q=np.zeros(1), inverse=np.zeros(geom.n, dtype=np.intp), h=geom.diffuse_basis,
                          shapes=lambda params, q: (1.0,), to_params=to_params,
                          coefficients=coefficients)

    def eval_prepared(self, params: ParamValues, geom: Geometry) -> FloatArray:
        """kd/pi above the horizon: one (N, C) pass."""
        return np.where(geom.mask[:, None], per_channel(params, "kd") / np.pi, 0.0)

    def reference_mp(self, params: ParamValues, wi: Sequence[float], wo: Sequence[float]) -> list:
        """kd / pi per channel at the working precision of mpmath (the caller sets 50 digits)."""
        count, ch = channels_mp(params, ["kd"])
        if not above_horizon_mp(wi, wo):
            return [mpmath.mpf(0)] * count
        return [kd / mpmath.pi for kd in ch["kd"]]


VARIANTS = (Lambert,)
