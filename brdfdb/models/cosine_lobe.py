"""The cosine-power lobe shared by Phong (1975) and Blinn-Phong (1977): kd/pi + ks [norm] max(c, 0)^n.

References
----------
B. T. Phong, "Illumination for Computer Generated Pictures", CACM 18(6), 1975, eq. (2): c = R.V.
J. F. Blinn, "Models of Light Reflection for Computer Synthesized Pictures", SIGGRAPH 1977,
distribution D1: c = N.H.
R. R. Lewis, "Making Shaders More Physically Plausible", CGF 13(2), 1994, Sec. 3: the
normalisation (n + 2) / (2 pi); T. Akenine-Moller et al., *Real-Time Rendering*, 3rd ed., 2008,
eq. (7.48): (n + 8) / (8 pi).

A model names its cosine (:meth:`CosinePowerLobe.lobe_cosine`, and its mpmath twin) and k of
the normalisation (n + k) / (k pi); everything else (the prepared geometry, the fitter's linear
form, the evaluation without (N, C) temporaries, the mpmath reference) is here. At n = 0 the
lobe is 1 over the whole upper hemisphere (0^0 = 1, as numpy's power gives).
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cached_property
from typing import ClassVar

import mpmath
import numpy as np
from numpy.typing import ArrayLike

from brdfdb.models.base import Geometry, LinearForm, Model, Param, ParamValues, UniqueLut, plain_coefficients
from brdfdb.models.channel_values import per_channel, shared
from brdfdb.models.diffuse import KD
from brdfdb.models.reference import above_horizon_mp, channels_mp, cosine_lobe_mp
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

#: Floor of n log q in the fitter's lobe shapes: e^-240 = 6e-105 counts as 0 there.
LOG_TINY = -240.0


class LobeGeometry(Geometry):
    """Geometry with what the cosine lobes reuse across calls: the lobe cosines clamped at 0
    and masked (R.V itself is the shared, cancellation-free ``Geometry.cos_r``)."""

    @cached_property
    def mask_f(self) -> FloatArray:
        return self.mask.astype(np.float64)

    @cached_property
    def base_r(self) -> FloatArray:
        """max(R.V, 0), and 0 below the horizon: x^n is then the masked lobe for every n > 0."""
        return np.where(self.mask, np.maximum(self.cos_r, 0.0), 0.0)

    @cached_property
    def base_h(self) -> FloatArray:
        """max(N.H, 0), and 0 below the horizon."""
        return np.where(self.mask, np.maximum(self.cos_h, 0.0), 0.0)


def lobe_form(geom: LobeGeometry, base: FloatArray, normalization: int | None, ks: Param) -> LinearForm:
    """f = kd (mask/pi) + ks [(n + k)/(k pi)] base^n as a LinearForm grouped on base's distinct values."""
    lut = UniqueLut.of(base)
    with np.errstate(divide="ignore"):
        log_q = np.log(lut.values)

    def shapes(params: ParamValues, q: FloatArray) -> tuple[float, FloatArray]:
        """q^n as exp(max(n log q, LOG_TINY)) from log q formed once (relative error below
        LOG_TINY * 2^-52 = 5e-14): no subnormal results, which are ~100x slower; n = 0 gives 1
        (0^0 = 1, the mask in h leaves the lobe)."""
        n = shared(params, "n")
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
                      upper=(KD.upper, ks.upper), q=lut.values, inverse=lut.inverse,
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
        n = shared(params, "n")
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
        return lobe_eval(per_channel(params, "kd"), per_channel(params, "ks") * scale, lobe, g)

    def reference_mp(self, params: ParamValues, wi: Sequence[float], wo: Sequence[float]) -> list:
        """kd/pi + ks [(n+k)/(k pi)] max(c, 0)^n from the exact float inputs, in mpmath."""
        count, ch = channels_mp(params, ["kd", "ks"])
        if not above_horizon_mp(wi, wo):
            return [mpmath.mpf(0)] * count
        cosine = self.lobe_cosine_mp(wi, wo)
        return [kd / mpmath.pi + ks * cosine_lobe_mp(cosine, params, self.normalized, self.norm_k)
                for kd, ks in zip(ch["kd"], ch["ks"], strict=True)]
