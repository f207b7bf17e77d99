"""Lafortune's generalised cosine lobes (heuristic): one or two lobes over a Lambertian term.

References
----------
E. P. F. Lafortune, S.-C. Foo, K. E. Torrance, D. P. Greenberg, "Non-Linear Approximation of
Reflectance Functions", SIGGRAPH 1997, Sec. 3: each lobe is a cosine power of a generalised dot
product, f = sum_j [C_x,j u_x v_x + C_y,j u_y v_y + C_z,j u_z v_z]^n_j, with u the direction to
the light and v to the viewer; C_x = C_y for isotropic lobes; -C_x = C_z gives Phong's lobe, C_x > 0
retro-reflection, |C_x| > C_z off-specular reflection toward grazing angles.
A. Ngan, F. Durand, W. Matusik, "Experimental Analysis of BRDF Models", EGSR 2005: Lafortune's
lobes among the seven models fitted to MERL.

Form used here: the size of (C_xy, C_z) only rescales the lobe by |C|^n, which the weight ks
absorbs, so each lobe's coefficients are its direction alone, C_xy = cos(psi), C_z = sin(psi):

    f = kd / pi + sum_j ks_j max(0, cos(psi_j) (x_i x_o + y_i y_o) + sin(psi_j) z_i z_o)^n_j

psi = 3 pi / 4 is Phong's lobe (scaled by 2^(-n/2)), pi/2 a lobe about the normal, below pi/2
retro-reflection, above 3 pi / 4 off-specular. The bracket is at most 1, so ks_j is the lobe's
largest possible value in sr^-1. Normalisation: ``peak`` (not energy-normalised). The bracket
is formed in twice the working precision (:func:`brdfdb.geometry.scaled_dot`): it cancels as
Phong's R.V does. At n = 0 a lobe is 1 over the whole upper hemisphere (0^0 = 1, as ``spow``).
Reciprocal (the bracket is symmetric in wi and wo) and isotropic.

Variants: ``one_lobe`` (ks, psi, n), ``two_lobes`` (ks1, psi1, n1, ks2, psi2, n2).

Parameters
----------
=========  =====  =========  =======  ========================================================
name       unit   bounds     default  guide
=========  =====  =========  =======  ========================================================
kd         1      [0, 1]     0.5      per channel, linear: diffuse albedo (see lambert1760)
ks, ks1/2  sr^-1  [0, 1e6]   1        per channel, linear: the lobe's weight
n, n1/2    1      [0, 1e6]   10, 3    shared, log: lobe sharpness, as Phong's n
psi, psi1  rad    [0, pi]    2.356    shared: lobe direction; 3 pi/4 Phong-like, pi/2 about the
                                      normal, < pi/2 retro-reflective, > 3 pi/4 off-specular
                                      (psi2 default 0.94: a retro lobe)
=========  =====  =========  =======  ========================================================
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import mpmath
import numpy as np

from brdfdb.geometry import scaled_dot
from brdfdb.models.base import Geometry, Model, Param, ParamValues
from brdfdb.models.channel_values import shared
from brdfdb.models.cosine_lobe import KS_PEAK, N_EXPONENT
from brdfdb.models.diffuse import KD
from brdfdb.models.reference import above_horizon_mp, channels_mp, vector_mp
from brdfdb.safemath import FloatArray, spow

PSI = Param(name="psi", unit="rad", lower=0.0, upper=float(np.pi), default=0.75 * np.pi, per_channel=False,
            log_scale=False, linear=False,
            guide="lobe direction: 3pi/4 Phong-like, pi/2 about the normal, <pi/2 retro, >3pi/4 off-specular")


def lobe_coefficients(psi: float) -> tuple[float, float, float]:
    """(C_x, C_y, C_z) = (cos psi, cos psi, sin psi), as float64 rounds them."""
    c, s = float(np.cos(psi)), float(np.sin(psi))
    return c, c, s


class _Lafortune(Model):
    name = "lafortune1997"
    category = "heuristic"
    reference = ("Lafortune et al., SIGGRAPH 1997, Sec. 3: sum_j ks_j [C_xy (x_i x_o + y_i y_o) + "
                 "C_z z_i z_o]^n_j, (C_xy, C_z) = (cos psi, sin psi)")
    normalization = "peak"
    specular_lobe = "generalized_cosine"
    lobe_names: tuple[tuple[str, str, str], ...]  # (ks, psi, n) names of each lobe

    def lobe(self, params: ParamValues, geom: Geometry, psi: str, n: str) -> FloatArray:
        """max(0, bracket)^n, 0 below the horizon (n = 0: 1 above it)."""
        dot = scaled_dot(geom.wi, geom.wo, lobe_coefficients(shared(params, psi)))
        return np.where(geom.mask, spow(dot, shared(params, n)), 0.0)

    def lobes(self, params: ParamValues, geom: Geometry) -> dict[str | None, FloatArray]:
        out: dict[str | None, FloatArray] = {"kd": geom.diffuse_basis}
        for ks, psi, n in self.lobe_names:
            out[ks] = self.lobe(params, geom, psi, n)[:, None]
        return out

    def reference_mp(self, params: ParamValues, wi: Sequence[float], wo: Sequence[float]) -> list:
        """kd/pi + sum ks max(0, bracket)^n in mpmath, the bracket's coefficients as float64 rounds
        cos psi and sin psi (at a cancelling bracket their 1-ulp rounding alone moves the lobe by
        more than the 1e-9 tolerance: a property of the parameter, not of the evaluation)."""
        count, ch = channels_mp(params, ["kd", *(ks for ks, _, _ in self.lobe_names)])
        if not above_horizon_mp(wi, wo):
            return [mpmath.mpf(0)] * count
        u, v = vector_mp(wi), vector_mp(wo)
        shapes = []
        for _, psi, n in self.lobe_names:
            cx, cy, cz = (mpmath.mpf(c) for c in lobe_coefficients(shared(params, psi)))
            bracket = cx * u[0] * v[0] + cy * u[1] * v[1] + cz * u[2] * v[2]
            shapes.append(mpmath.power(max(bracket, mpmath.mpf(0)), mpmath.mpf(shared(params, n))))
        return [ch["kd"][c] / mpmath.pi + sum(ch[ks][c] * s for (ks, _, _), s in
                                              zip(self.lobe_names, shapes, strict=True))
                for c in range(count)]


class LafortuneOneLobe(_Lafortune):
    """One generalised cosine lobe over a Lambertian term."""

    variant = "one_lobe"
    title = "Lafortune (one generalised cosine lobe)"
    params = (KD, KS_PEAK, N_EXPONENT, PSI)  # n first: the fitter's lobe checks name the first shape
    lobe_names = (("ks", "psi", "n"),)


class LafortuneTwoLobes(_Lafortune):
    """Two generalised cosine lobes over a Lambertian term (e.g. a specular and a retro lobe)."""

    variant = "two_lobes"
    title = "Lafortune (two generalised cosine lobes)"
    params = (KD, replace(KS_PEAK, name="ks1"), replace(N_EXPONENT, name="n1"), replace(PSI, name="psi1"),
              replace(KS_PEAK, name="ks2"), replace(N_EXPONENT, name="n2", default=3.0),
              replace(PSI, name="psi2", default=0.3 * np.pi))
    lobe_names = (("ks1", "psi1", "n1"), ("ks2", "psi2", "n2"))
    specular_lobes = 2


VARIANTS = (LafortuneOneLobe, LafortuneTwoLobes)
