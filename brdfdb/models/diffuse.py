"""The Lambertian term kd / pi that every model with a diffuse part adds: its one parameter.

References
----------
J. H. Lambert, *Photometria*, 1760 (the cosine law); as a BRDF f_d = kd / pi, whose
directional albedo is kd exactly (Nicodemus et al., NBS Monograph 160, 1977).

The basis kd multiplies is :attr:`brdfdb.models.base.Geometry.diffuse_basis` (mask / pi).
"""

from __future__ import annotations

from dataclasses import replace

from brdfdb.models.base import Param

KD = Param(
    name="kd", unit="1", lower=0.0, upper=1.0, default=0.5, per_channel=True, log_scale=False,
    linear=True, guide="diffuse albedo, f_d = kd/pi: 0 metals, 0.02-0.05 black paint, 0.2-0.4 paints, "
                       "0.8-0.95 snow/Spectralon",
)

#: The same kd for the microfacet models, 0 by default: their default is a pure specular surface
#: (Mitsuba's ``roughconductor``), where Lambert's and the cosine lobes' is a mid-grey diffuser.
KD_SPECULAR = replace(KD, default=0.0)
