"""Phong's specular highlight around the mirror direction (heuristic), as a BRDF.

References
----------
B. T. Phong, "Illumination for Computer Generated Pictures", CACM 18(6), 311-317, 1975,
eq. (1)-(2): I = Ia + kd cos(i) + W(i) cos^n(s), with s the angle between the mirror direction
R of the light and the view direction V.
R. R. Lewis, "Making Shaders More Physically Plausible", Computer Graphics Forum 13(2), 1994,
Sec. 3: the normalisation (n + 2) / (2 pi) of the lobe.

BRDF form used here (both variants): the cos(i) of Phong's illumination equation is the
cos(theta_i) of the rendering equation, not part of f, so

* ``classic``:    f = kd / pi + ks (R.V)^n
* ``normalized``: f = kd / pi + ks (n + 2) / (2 pi) (R.V)^n

with R.V clamped at 0 and R = (-x, -y, z) the mirror of wi about the normal. Both are
reciprocal (R.V is symmetric in wi and wo). ``classic`` is *not* energy-normalised: its ks is the
peak value in sr^-1 and the specular albedo at normal incidence is 2 pi ks / (n + 2).
``normalized`` makes ks the specular albedo at normal incidence (exactly; lower elsewhere, as
the horizon cuts the lobe), so kd + ks <= 1 conserves energy. Phong's ambient term Ia is a
stand-in for indirect light, a property of the scene and not of the surface: it has no place in
a BRDF and is left out. Phong's W(i) (constant in practice) becomes the constant ks.

At n = 0 the lobe is 1 over the whole upper hemisphere (0^0 = 1, as in ``spow``), also where
R.V <= 0; for any n > 0 it is 0 there. R.V is computed without cancellation error
(:func:`brdfdb.geometry.mirror_cosine`), so the lobe keeps full relative accuracy even where R.V is near 0.

Parameters
----------
========  ======  =========  =======  ==========================================================
name      unit    bounds     default  guide
========  ======  =========  =======  ==========================================================
kd        1       [0, 1]     0.5      per channel, linear: diffuse albedo (see lambert1760)
ks        sr^-1   [0, 1e6]   1        ``classic``: per channel, linear; peak of the lobe above kd/pi
ks        1       [0, 1]     0.5      ``normalized``: per channel, linear; specular albedo
n         1       [0, 1e6]   10       shared, log scale: 1-10 broad sheen, 100-1000 glossy
                                      plastic/paint, 1e4 and above near mirror
========  ======  =========  =======  ==========================================================
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cached_property
from typing import ClassVar

import mpmath
import numpy as np
from numpy.typing import ArrayLike

from brdfdb.errors import BrdfdbError
from brdfdb.models.base import Geometry, LinearForm, Model, Param, ParamValues, plain_coefficients
from brdfdb.models.lambert1760 import KD, above_horizon_mp, channels_mp
from brdfdb.safemath import FloatArray

N_EXPONENT = Param(
    name="n", unit="1", lower=0.0, upper=1e6, default=10.0, per_channel=False, log_scale=True,
    linear=False, guide="1-10 broad sheen, 100-1000 glossy plastic/paint, 1e4+ near mirror",
)
KS_PEAK = Param(
    name="ks", unit="sr^-1", lower=0.0, upper=1e6, default=1.0, per_channel=True, log_scale=False,
    linear=True, guide="lobe peak in sr^-1; specular albedo at normal incidence is 2 pi ks/(n+2)",
)
KS_ALBEDO = Param(
    name="ks", unit="1", lower=0.0, upper=1.0, default=0.5, per_channel=True, log_scale=False,
    linear=True, guide="specular albedo at normal incidence; kd + ks <= 1 conserves energy",
)



def shared_scalar(params: ParamValues, name: str) -> float:
    """A shared (not per-channel) parameter as one float."""
    value = np.asarray(params[name], dtype=np.float64)
    if value.size != 1:
        raise BrdfdbError(f"parameter {name!r} is shared across channels; give one value, got {value.size}")
    return float(value.reshape(-1)[0])


class LobeGeometry(Geometry):
    """Geometry with what the Phong-type lobes reuse across calls: the lobe cosines clamped at 0
    and masked, and the kd basis (R.V itself is the shared, cancellation-free ``Geometry.cos_r``)."""

    @cached_property
    def mask_f(self) -> FloatArray:
        return self.mask.astype(np.float64)

    @cached_property
    def diffuse_basis(self) -> FloatArray:
        return (self.mask_f / np.pi)[:, None]

    @cached_property
    def base_r(self) -> FloatArray:
        """max(R.V, 0), and 0 below the horizon: x^n is then the masked lobe for every n > 0."""
        return np.where(self.mask, np.maximum(self.cos_r, 0.0), 0.0)

    @cached_property
    def base_h(self) -> FloatArray:
        """max(N.H, 0), and 0 below the horizon."""
        return np.where(self.mask, np.maximum(self.cos_h, 0.0), 0.0)


#: Floor of n log q in the fitter's lobe shapes: e^-240 = 6e-105 counts as 0 there.
LOG_TINY = -240.0


def distinct(x: FloatArray) -> tuple[FloatArray, np.ndarray | None]:
    """(distinct values, inverse map) of x; (x, None) when few values repeat (no gain)."""
    uniq, inverse = np.unique(x, return_inverse=True)
    if 2 * uniq.size > x.size:
        return x, None
    return uniq, inverse.reshape(-1).astype(np.intp)


def lobe_form(geom: LobeGeometry, base: FloatArray, normalization: int | None, ks: Param) -> LinearForm:
    """f = kd (mask/pi) + ks [(n + k)/(k pi)] base^n as a LinearForm grouped on base's distinct values."""
    q, inverse = distinct(base)
    with np.errstate(divide="ignore"):
        log_q = np.log(q)

    def shapes(params: ParamValues, q: FloatArray) -> tuple[float, FloatArray]:
        """q^n as exp(max(n log q, LOG_TINY)) from log q formed once (relative error below
        LOG_TINY * 2^-52 = 5e-14): no subnormal results, which are ~100x slower; n = 0 gives 1
        (0^0 = 1, the mask in h leaves the lobe)."""
        n = shared_scalar(params, "n")
        scale = (n + normalization) / (normalization * np.pi) if normalization else 1.0
        if n == 0.0:
            return 1.0, np.full(q.size, scale)
        t = np.multiply(log_q, n)
        np.maximum(t, LOG_TINY, out=t)
        lobe = np.exp(t, out=t)
        if scale != 1.0:
            lobe *= scale
        return 1.0, lobe

    to_params, coefficients = plain_coefficients(("kd", "ks"))
    return LinearForm(names=("kd", "ks"), replaces=("kd", "ks"), lower=(KD.lower, ks.lower),
                      upper=(KD.upper, ks.upper), q=q, inverse=inverse,
                      h=np.column_stack([geom.diffuse_basis[:, 0], geom.mask_f]), shapes=shapes,
                      to_params=to_params, coefficients=coefficients)


def lobe_geometry(geom: Geometry) -> LobeGeometry:
    """geom itself if it is a LobeGeometry, else one built on the same directions."""
    return geom if isinstance(geom, LobeGeometry) else LobeGeometry(geom.wi, geom.wo)


def masked_power(base: FloatArray, n: float, geom: LobeGeometry) -> FloatArray:
    """base^n with base >= 0 already masked; n = 0 gives the mask (0^0 = 1 only above the horizon)."""
    if n == 0.0:
        return geom.mask_f
    with np.errstate(under="ignore"):  # a sharp lobe underflows to 0 off its peak, as it should
        return np.power(base, n)


def channel_values(params: ParamValues, name: str) -> FloatArray:
    """A per-channel parameter as a 1-d float array (length 1 broadcasts)."""
    return np.atleast_1d(np.asarray(params[name], dtype=np.float64)).reshape(-1)


def lobe_eval(kd: FloatArray, ks_scaled: FloatArray, lobe: FloatArray, geom: LobeGeometry) -> FloatArray:
    """kd/pi * mask + ks * lobe, (N, C), built channel by channel (no (N, C) temporaries)."""
    count = max(kd.size, ks_scaled.size)
    kd, ks_scaled = np.broadcast_to(kd, (count,)), np.broadcast_to(ks_scaled, (count,))
    out = np.empty((geom.n, count))
    for c in range(count):
        col = out[:, c]
        np.multiply(lobe, ks_scaled[c], out=col)
        col += (kd[c] / np.pi) * geom.mask_f
    return out


class CosinePowerLobe(Model):
    """kd/pi + ks [(n+k)/(k pi)] max(c, 0)^n for a per-pair cosine c: the shared form of Phong
    (c = R.V, k = 2) and Blinn-Phong (c = N.H, k = 8). Subclasses name the cosine and k."""

    category = "heuristic"
    normalized: ClassVar[bool]
    norm_k: ClassVar[int]  # the normalisation (n + k) / (k pi)

    def lobe_cosine(self, geom: LobeGeometry) -> FloatArray:
        """The cosine raised to n, 0 where masked."""
        raise NotImplementedError

    def lobe_cosine_mp(self, wi: Sequence[float], wo: Sequence[float]) -> mpmath.mpf:
        """The same cosine from the exact float inputs, in mpmath."""
        raise NotImplementedError

    def prepare(self, wi: ArrayLike, wo: ArrayLike) -> Geometry:
        return LobeGeometry(wi, wo)

    def _lobe(self, params: ParamValues, geom: LobeGeometry) -> tuple[FloatArray, float]:
        """The unscaled lobe max(c, 0)^n (masked) and the normalisation factor."""
        n = shared_scalar(params, "n")
        scale = (n + self.norm_k) / (self.norm_k * np.pi) if self.normalized else 1.0
        return masked_power(self.lobe_cosine(geom), n, geom), scale

    def lobes(self, params: ParamValues, geom: Geometry) -> dict[str | None, FloatArray]:
        g = lobe_geometry(geom)
        lobe, scale = self._lobe(params, g)
        return {"kd": g.diffuse_basis, "ks": (lobe * scale)[:, None]}

    def linear_form(self, geom: Geometry) -> LinearForm:
        g = lobe_geometry(geom)
        return lobe_form(g, self.lobe_cosine(g), self.norm_k if self.normalized else None, self.param("ks"))

    def eval_prepared(self, params: ParamValues, geom: Geometry) -> FloatArray:
        """Same values as the base class from :meth:`lobes`, without (N, C) temporaries."""
        g = lobe_geometry(geom)
        lobe, scale = self._lobe(params, g)
        return lobe_eval(channel_values(params, "kd"), channel_values(params, "ks") * scale, lobe, g)

    def reference_mp(self, params: ParamValues, wi: Sequence[float], wo: Sequence[float]) -> list:
        """kd/pi + ks [(n+k)/(k pi)] max(c, 0)^n from the exact float inputs, in mpmath."""
        count, ch = channels_mp(params, ["kd", "ks"])
        if not above_horizon_mp(wi, wo):
            return [mpmath.mpf(0)] * count
        cosine = self.lobe_cosine_mp(wi, wo)
        return [kd / mpmath.pi + ks * lobe_mp(cosine, params, self.normalized, self.norm_k)
                for kd, ks in zip(ch["kd"], ch["ks"], strict=True)]


class _Phong(CosinePowerLobe):
    name = "phong1975"
    norm_k = 2
    cosine: ClassVar[str] = "R.V"  # the cosine raised to n (Blinn-Phong's is N.H)

    def lobe_cosine(self, geom: LobeGeometry) -> FloatArray:
        return geom.base_r

    def lobe_cosine_mp(self, wi: Sequence[float], wo: Sequence[float]) -> mpmath.mpf:
        """R.V with R = (-x, -y, z) of wi."""
        x = [mpmath.mpf(float(v)) for v in wi]
        y = [mpmath.mpf(float(v)) for v in wo]
        return -x[0] * y[0] - x[1] * y[1] + x[2] * y[2]


def lobe_mp(cosine: mpmath.mpf, params: ParamValues, normalized: bool, k: int) -> mpmath.mpf:
    """max(cosine, 0)^n, times (n + k) / (k pi) when normalized (k = 2 Phong, 8 Blinn)."""
    n = mpmath.mpf(shared_scalar(params, "n"))
    value = mpmath.power(max(cosine, mpmath.mpf(0)), n)  # mpmath: 0**0 = 1
    return value * (n + k) / (k * mpmath.pi) if normalized else value


class PhongClassic(_Phong):
    """f = kd/pi + ks (R.V)^n, Phong 1975 eq. (2) in BRDF form; not energy-normalised."""

    variant = "classic"
    title = "Phong (classic)"
    reference = "Phong, CACM 18(6) 1975, eq. (2); BRDF f = kd/pi + ks (R.V)^n"
    normalized = False
    params = (KD, KS_PEAK, N_EXPONENT)


class PhongNormalized(_Phong):
    """f = kd/pi + ks (n+2)/(2 pi) (R.V)^n, Phong's lobe with Lewis' 1994 normalisation."""

    variant = "normalized"
    title = "Phong (energy-normalised, Lewis 1994)"
    reference = "Phong, CACM 18(6) 1975, eq. (2); normalisation (n+2)/(2 pi), Lewis, CGF 13(2) 1994"
    normalized = True
    params = (KD, KS_ALBEDO, N_EXPONENT)


VARIANTS = (PhongClassic, PhongNormalized)
