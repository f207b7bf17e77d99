"""Microfacet building blocks: distributions D, masking G, and the shared evaluation machinery.

References
----------
R. L. Cook, K. E. Torrance, "A Reflectance Model for Computer Graphics", ACM TOG 1(1), 1982,
Sec. 4.1 (Beckmann and Gaussian D, V-groove G).
P. Beckmann, A. Spizzichino, *The Scattering of Electromagnetic Waves from Rough Surfaces*, 1963.
B. Walter, S. R. Marschner, H. Li, K. E. Torrance, "Microfacet Models for Refraction through
Rough Surfaces", EGSR 2007: eq. (23) G = G1(i) G1(o); Beckmann D eq. (25), exact Smith G1
eq. (25) (erf form), rational approximation eq. (27); GGX D eq. (33), G1 eq. (34).

Conventions
-----------
Every D here is *normalised*: the integral of D(h) cos(theta_h) over the hemisphere is 1
(Walter 2007 eq. 4). Every D is written in tan^2(theta_h), computed from the *unnormalised*
half vector h = wi + wo as (h_x^2 + h_y^2) / h_z^2: floating-point addition is correctly
rounded, so this keeps full relative accuracy even at a sharp peak (m = 1e-4), where the
cosine of the normalised half vector would lose it. For the same reason the masking terms take
tan^2(theta) of the direction, (x^2 + y^2) / z^2.

``m`` is the RMS slope of the microfacets (Beckmann's m = Walter's alpha_b = Mitsuba's
``alpha``; for GGX alpha_g, the same scale parameter). It is floored at ``ALPHA_MIN`` = 1e-4
(pbrt-v4 floors alpha likewise) so that no expression divides by zero.

Speed: the fitter evaluates about 1.5 million direction pairs per call. Everything that does
not depend on parameters is cached in :class:`MicrofacetGeometry`; D is evaluated on the
unique tan^2(theta_h) values and Fresnel on the unique cos(theta_d) values of the set (the MERL
grid has about 21,000 and 7,900 of them) and gathered back.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import ClassVar

import mpmath
import numpy as np
from numpy.typing import ArrayLike
from scipy import special

from brdfdb.errors import BrdfdbError
from brdfdb.models.base import Geometry, Model, Param, ParamValues
from brdfdb.models.fresnel import (
    fresnel_conductor,
    fresnel_conductor_mp,
    fresnel_dielectric,
    fresnel_schlick_1mc,
    fresnel_schlick_mp,
)
from brdfdb.safemath import COS_EPSILON, FloatArray

#: Smallest roughness used in any expression (the declared lower bound of m).
ALPHA_MIN = 1e-4
#: Walter 2007 eq. (27): the rational Smith-Beckmann G1 is exactly 1 from a = 1.6 on.
RATIONAL_G1_CUTOFF = 1.6
_SQRT_PI = float(np.sqrt(np.pi))


def _alpha(m: float) -> float:
    return max(float(m), ALPHA_MIN)


def _scaled(x: ArrayLike, k: float) -> FloatArray:
    """x * k as a fresh array (0-d included), to be worked on in place."""
    x = np.asarray(x, dtype=np.float64)
    return np.multiply(x, k, out=np.empty(x.shape))


# ---------------------------------------------------------------------------------------------
# Distributions (normalised: integral of D cos(theta_h) d omega = 1)


def beckmann_d(tan2_h: ArrayLike, m: float) -> FloatArray:
    """Beckmann: exp(-tan^2/m^2) / (pi m^2 cos^4), Walter 2007 eq. (25); 0 where exp underflows."""
    t = np.asarray(tan2_h, dtype=np.float64)
    m2 = _alpha(m) ** 2
    with np.errstate(under="ignore", over="ignore"):
        return np.exp(-t / m2) * (1.0 + t) ** 2 / (np.pi * m2)  # 1/cos^4 = (1 + tan^2)^2


def ggx_d(tan2_h: ArrayLike, m: float) -> FloatArray:
    """GGX / Trowbridge-Reitz: m^2 / (pi cos^4 (m^2 + tan^2)^2), Walter 2007 eq. (33)."""
    t = np.asarray(tan2_h, dtype=np.float64)
    m2 = _alpha(m) ** 2
    return m2 * ((1.0 + t) / (m2 + t)) ** 2 / np.pi


def gaussian_integral(m: float) -> float:
    """I(m) = int_0^{pi/2} exp(-(a/m)^2) sin(2a) da, in closed form.

    Completing the square in exp(-a^2/m^2 + 2ia) gives the half-line part m F(m) (F: Dawson's
    integral) minus the tail beyond pi/2, which is Im of -(sqrt(pi)/2) m exp(-pi^2/(4m^2))
    w(m + i pi/(2m)) (w: Faddeeva function); the tail vanishes below m ~ 0.2.
    """
    m = _alpha(m)
    y = np.pi / (2.0 * m)
    with np.errstate(under="ignore"):
        tail = 0.5 * _SQRT_PI * m * np.exp(-y * y) * np.imag(special.wofz(m + 1j * y))
    return float(m * special.dawsn(m) + tail)


def gaussian_norm(m: float) -> float:
    """c such that the Gaussian D = c exp(-(theta_h/m)^2) has int D cos d omega = 1: 1/(pi I(m))."""
    return 1.0 / (np.pi * gaussian_integral(m))


def gaussian_d(tan2_h: ArrayLike, m: float) -> FloatArray:
    """Cook-Torrance 1982 Gaussian D = c exp(-(theta_h/m)^2), c from :func:`gaussian_norm`."""
    m = _alpha(m)
    theta_h = np.arctan(np.sqrt(np.asarray(tan2_h, dtype=np.float64)))
    with np.errstate(under="ignore"):
        return gaussian_norm(m) * np.exp(-((theta_h / m) ** 2))


# ---------------------------------------------------------------------------------------------
# Masking-shadowing


#: Beyond a = 6, erf(a) and exp(-a^2)/(a sqrt(pi)) are within 2.2e-17 of 1 and 0: the exact
#: Smith-Beckmann G1 rounds to exactly 1 in float64 there.
EXACT_G1_ONE = 6.0


def _below_cutoff(a: FloatArray, cutoff: float, formula: Callable[[FloatArray], FloatArray]) -> FloatArray:
    """formula(a) where a < cutoff, 1 elsewhere; when few directions are below the cut-off
    (smooth surfaces) only those are computed."""
    below = a < cutoff
    count = int(np.count_nonzero(below))
    if 4 * count > a.size:
        out = np.asarray(formula(np.minimum(a, cutoff)))  # clamp keeps the unused branch finite (a = inf)
        np.copyto(out, 1.0, where=~below)
        return out
    out = np.ones(a.shape)
    if count:
        idx = np.flatnonzero(below)
        out.flat[idx] = formula(a.flat[idx])
    return out


def _exact_g1(a: FloatArray) -> FloatArray:
    with np.errstate(under="ignore"):
        return 2.0 / (1.0 + special.erf(a) + np.exp(-a * a) / (_SQRT_PI * a))


def _rational_g1(a: FloatArray) -> FloatArray:
    g = a * 2.181  # Horner, in place: this runs on every direction of every fit evaluation
    g += 3.535
    g *= a
    den = a * 2.577
    den += 2.276
    den *= a
    den += 1.0
    g /= den
    return g


def smith_g1_beckmann(cot: ArrayLike, m: float) -> FloatArray:
    """Exact Smith G1 for Beckmann, Walter 2007 eq. (25): 2 / (1 + erf(a) + exp(-a^2)/(a sqrt(pi))).

    Takes cot(theta) of the direction (inf at the normal); a = cot / m is Walter's a.
    """
    return _below_cutoff(_scaled(cot, 1.0 / _alpha(m)), EXACT_G1_ONE, _exact_g1)


def smith_g1_beckmann_rational(cot: ArrayLike, m: float) -> FloatArray:
    """Walter 2007 eq. (27), as in Mitsuba 3: (3.535a + 2.181a^2)/(1 + 2.276a + 2.577a^2), 1 for a >= 1.6.

    Takes cot(theta) (a = cot / m). Within 0.35 % of :func:`smith_g1_beckmann` (Walter's
    claim; measured 0.31 %); the product G1(i) G1(o) differs by up to 0.63 %. The fit overshoots
    1 slightly below the cut-off (at most 1.0000613, near a = 1.589); Mitsuba shares this.
    """
    return _below_cutoff(_scaled(cot, 1.0 / _alpha(m)), RATIONAL_G1_CUTOFF, _rational_g1)


def smith_g1_ggx(tan2: ArrayLike, m: float) -> FloatArray:
    """Exact Smith G1 for GGX, Walter 2007 eq. (34): 2 / (1 + sqrt(1 + m^2 tan^2))."""
    g = _scaled(tan2, _alpha(m) ** 2)
    g += 1.0
    np.sqrt(g, out=g)
    g += 1.0
    return np.divide(2.0, g, out=g)


def vgroove_g(cos_h: ArrayLike, cos_i: ArrayLike, cos_o: ArrayLike, cos_d: ArrayLike) -> FloatArray:
    """Cook-Torrance 1982 (Torrance-Sparrow V-groove) G = min(1, 2 NH NV / VH, 2 NH NL / VH)."""
    cos_h, cos_i, cos_o, cos_d = (np.asarray(a, dtype=np.float64) for a in (cos_h, cos_i, cos_o, cos_d))
    with np.errstate(divide="ignore", invalid="ignore"):
        g = np.minimum(1.0, 2.0 * cos_h * np.minimum(cos_i, cos_o) / cos_d)
    return np.where(cos_d > 0.0, np.maximum(g, 0.0), 0.0)


DISTRIBUTIONS: dict[str, Callable[[ArrayLike, float], FloatArray]] = {
    "beckmann": beckmann_d,
    "ggx": ggx_d,
    "gaussian": gaussian_d,
}
#: Smith G1 forms and the direction quantity each takes ("cot": cot(theta), "tan2": tan^2(theta)).
SMITH_G1: dict[str, tuple[Callable[[ArrayLike, float], FloatArray], str]] = {
    "beckmann": (smith_g1_beckmann, "cot"),
    "beckmann_rational": (smith_g1_beckmann_rational, "cot"),
    "ggx": (smith_g1_ggx, "tan2"),
}


# ---------------------------------------------------------------------------------------------
# Cached geometry


@dataclass(frozen=True)
class UniqueLut:
    """Distinct values of a per-pair quantity and the map back (None: the values themselves)."""

    values: FloatArray
    inverse: np.ndarray | None

    @classmethod
    def of(cls, x: FloatArray) -> UniqueLut:
        uniq, inverse = np.unique(x, return_inverse=True)
        if 2 * uniq.size > x.size:  # few repeats: a gather would cost more than it saves
            return cls(x, None)
        return cls(uniq, inverse.reshape(-1).astype(np.intp))

    def expand(self, y: FloatArray) -> FloatArray:
        """y evaluated on ``values`` (last axis) -> per pair."""
        return y if self.inverse is None else np.take(y, self.inverse, axis=-1)


def _tan2(w: FloatArray, valid: np.ndarray) -> FloatArray:
    """(x^2 + y^2) / z^2, 0 where not valid (masked pairs)."""
    z = np.where(valid, w[:, 2], 1.0)
    return np.where(valid, (w[:, 0] ** 2 + w[:, 1] ** 2) / (z * z), 0.0)


def _cot(w: FloatArray, valid: np.ndarray) -> FloatArray:
    """z / sqrt(x^2 + y^2): inf at the normal and where not valid (G1 = 1 there)."""
    r = np.sqrt(w[:, 0] ** 2 + w[:, 1] ** 2)
    with np.errstate(divide="ignore"):
        cot = np.where(valid, w[:, 2], 1.0) / r
    return np.where(valid, cot, np.inf)


class MicrofacetGeometry(Geometry):
    """Geometry plus the parameter-free microfacet quantities, all 0 (or neutral) where masked."""

    @cached_property
    def half_raw(self) -> FloatArray:
        """h = wi + wo, unnormalised (see the module notes on accuracy)."""
        return self.wi + self.wo

    @cached_property
    def tan2_h(self) -> FloatArray:
        return _tan2(self.half_raw, self.mask)

    @cached_property
    def tan2_i(self) -> FloatArray:
        return _tan2(self.wi, self.mask)

    @cached_property
    def tan2_o(self) -> FloatArray:
        return _tan2(self.wo, self.mask)

    @cached_property
    def cot_i(self) -> FloatArray:
        return _cot(self.wi, self.mask)

    @cached_property
    def cot_o(self) -> FloatArray:
        return _cot(self.wo, self.mask)

    @cached_property
    def all_valid(self) -> bool:
        """Every pair above the horizon (the kd term is then a constant per channel)."""
        return bool(self.mask.all())

    def smith_arg(self, kind: str, side: str) -> UniqueLut:
        """The distinct per-direction Smith arguments ("cot" or "tan2") of side "i" or "o"."""
        return getattr(self, f"lut_{kind}_{side}")

    @cached_property
    def cos_d_valid(self) -> FloatArray:
        """cos(theta_d) in (0, 1]; 1 where masked, so Fresnel stays finite there."""
        return np.where(self.mask, np.clip(self.cos_d, 0.0, 1.0), 1.0)

    @cached_property
    def one_minus_cos_d(self) -> FloatArray:
        """1 - cos(theta_d) = |wi - wo|^2 / (2 (2 + |wi + wo|)) for unit vectors; 0 where masked.

        Formed without the cancellation of 1 - cos_d near wi = wo (Schlick's (1 - c)^5).
        """
        diff = self.wi - self.wo
        d2 = np.einsum("ij,ij->i", diff, diff)
        h = np.sqrt(np.einsum("ij,ij->i", self.half_raw, self.half_raw))
        return np.where(self.mask, np.minimum(d2 / (2.0 * (2.0 + h)), 1.0), 0.0)

    @cached_property
    def inv_4cc(self) -> FloatArray:
        """1 / (4 cos_i cos_o), 0 where masked: the Walter 2007 eq. (20) denominator."""
        den = np.where(self.mask, 4.0 * self.cos_i * self.cos_o, 1.0)
        return np.where(self.mask, 1.0 / den, 0.0)

    @cached_property
    def vgroove_cc(self) -> FloatArray:
        """V-groove G / (cos_i cos_o) = min(1/(ci co), 2 NH/(VH ci), 2 NH/(VH co)); 0 where masked.

        Written without the product G * 1/(ci co), so nothing overflows at grazing angles.
        """
        ok = self.mask & (self.cos_d > 0.0)
        ci = np.where(ok, self.cos_i, 1.0)
        co = np.where(ok, self.cos_o, 1.0)
        t = 2.0 * np.where(ok, self.cos_h, 0.0) / np.where(ok, self.cos_d, 1.0)
        g = np.minimum(1.0 / (ci * co), t / np.maximum(ci, co))
        return np.where(ok, np.maximum(g, 0.0), 0.0)

    @cached_property
    def diffuse_basis(self) -> FloatArray:
        """mask / pi as (N, 1): the basis of kd."""
        return (self.mask / np.pi)[:, None]

    @cached_property
    def lut_h(self) -> UniqueLut:
        return UniqueLut.of(self.tan2_h)

    @cached_property
    def lut_d(self) -> UniqueLut:
        return UniqueLut.of(self.cos_d_valid)

    @cached_property
    def lut_1mc(self) -> UniqueLut:
        return UniqueLut.of(self.one_minus_cos_d)

    @cached_property
    def lut_tan2_i(self) -> UniqueLut:
        return UniqueLut.of(self.tan2_i)

    @cached_property
    def lut_tan2_o(self) -> UniqueLut:
        return UniqueLut.of(self.tan2_o)

    @cached_property
    def lut_cot_i(self) -> UniqueLut:
        return UniqueLut.of(self.cot_i)

    @cached_property
    def lut_cot_o(self) -> UniqueLut:
        return UniqueLut.of(self.cot_o)


# ---------------------------------------------------------------------------------------------
# Parameters shared by the microfacet models

KD = Param("kd", "1", 0.0, 1.0, 0.0, per_channel=True, log_scale=False, linear=True,
           guide="diffuse albedo, f_d = kd/pi; 0 for metals, 0.05-0.8 for plastics and paints")
KS = Param("ks", "1", 0.0, 1.0, 1.0, per_channel=True, log_scale=False, linear=True,
           guide="specular weight multiplying F D G (Mitsuba specular_reflectance); 1 is physical")
M = Param("m", "1", ALPHA_MIN, 1.0, 0.1, per_channel=False, log_scale=True, linear=False,
          guide="RMS facet slope (alpha): 0.001-0.01 slight imperfection; 0.1-0.3 rough; "
                "0.3-0.7 extremely rough")
F0 = Param("F0", "1", 0.0, 1.0, 0.04, per_channel=True, log_scale=False, linear=False,
           guide="reflectance at normal incidence: 0.02-0.05 plastics/glass; 0.5-1 metals")
ETA_CONDUCTOR = Param("eta", "1", 0.01, 10.0, 1.5, per_channel=True, log_scale=False, linear=False,
                      guide="real part of the index: 0.05-0.5 silver, gold, copper; 1-3 most other "
                            "metals; 1.3-2.5 dielectrics (with kappa 0)")
KAPPA = Param("kappa", "1", 0.0, 20.0, 0.0, per_channel=True, log_scale=False, linear=False,
              guide="extinction coefficient: 0 dielectrics; 2-10 metals in the visible")
ETA_DIELECTRIC = Param("eta", "1", 1.0, 10.0, 1.5, per_channel=False, log_scale=False, linear=False,
                       guide="relative index int_ior/ext_ior of the coating: 1.33 water, 1.49 "
                             "acrylic, 1.5 glass, 2.4 diamond")

FRESNEL_PARAMS: dict[str, tuple[Param, ...]] = {
    "conductor": (ETA_CONDUCTOR, KAPPA),
    "schlick": (F0,),
    "dielectric": (ETA_DIELECTRIC,),
}


def channel_array(params: ParamValues, name: str) -> FloatArray:
    """A per-channel parameter as a 1-d float array (length 1 broadcasts)."""
    return np.atleast_1d(np.asarray(params[name], dtype=np.float64)).reshape(-1)


def shared_value(params: ParamValues, name: str) -> float:
    """A shared parameter as one float."""
    value = np.asarray(params[name], dtype=np.float64)
    if value.size != 1:
        raise BrdfdbError(f"parameter {name!r} is shared across channels; give one value, got {value.size}")
    return float(value.reshape(-1)[0])


def fresnel_on(kind: str, params: ParamValues, x: FloatArray) -> FloatArray:
    """F of the given kind for per-channel parameters: shape (C, len(x)).

    x is cos(theta_d), except for ``schlick``, which takes 1 - cos(theta_d).
    """
    c = x[None, :]
    if kind == "conductor":
        return fresnel_conductor(c, channel_array(params, "eta")[:, None],
                                 channel_array(params, "kappa")[:, None])
    if kind == "schlick":
        return fresnel_schlick_1mc(c, channel_array(params, "F0")[:, None])
    if kind == "dielectric":
        return fresnel_dielectric(c, shared_value(params, "eta")) * np.ones((1, 1))
    raise BrdfdbError(f"unknown Fresnel kind {kind!r}")


class MicrofacetModel(Model):
    """f = kd/pi + ks F(cos_d) S, with S the channel-free part D G / (denominator).

    Subclasses give :meth:`specular` (S per pair, 0 where masked) and ``fresnel``.
    """

    category: ClassVar[str] = "simulation"
    fresnel: ClassVar[str]  # "conductor", "schlick" or "dielectric"

    def prepare(self, wi: ArrayLike, wo: ArrayLike) -> MicrofacetGeometry:
        return MicrofacetGeometry(wi, wo)

    def _geom(self, geom: Geometry) -> MicrofacetGeometry:
        if isinstance(geom, MicrofacetGeometry):
            return geom
        return MicrofacetGeometry(geom.wi, geom.wo)

    def specular(self, params: ParamValues, geom: MicrofacetGeometry) -> FloatArray:
        raise NotImplementedError

    def fresnel_lut(self, geom: MicrofacetGeometry) -> UniqueLut:
        """The distinct Fresnel arguments of the set (1 - cos_d for Schlick, else cos_d)."""
        return geom.lut_1mc if self.fresnel == "schlick" else geom.lut_d

    def fresnel_pairs(self, params: ParamValues, geom: MicrofacetGeometry) -> FloatArray:
        """F per channel and pair, (C, N)."""
        lut = self.fresnel_lut(geom)
        return lut.expand(fresnel_on(self.fresnel, params, lut.values))

    def lobes(self, params: ParamValues, geom: Geometry) -> dict[str | None, FloatArray]:
        g = self._geom(geom)
        spec = self.specular(params, g)
        ks_basis = self.fresnel_pairs(params, g) * spec  # (C, N): channel-major is the fast layout
        return {"kd": g.diffuse_basis, "ks": ks_basis.T}

    def eval_prepared(self, params: ParamValues, geom: Geometry) -> FloatArray:
        """Same values as the base class, built channel-major ((C, N), returned transposed) so
        that every step is one long contiguous loop; about twice as fast as (N, C) broadcasting."""
        g = self._geom(geom)
        spec = self.specular(params, g)
        lut = self.fresnel_lut(g)
        f_ks = fresnel_on(self.fresnel, params, lut.values) * channel_array(params, "ks")[:, None]
        kd = channel_array(params, "kd")
        count = max(f_ks.shape[0], kd.size)
        out = lut.expand(np.broadcast_to(f_ks, (count, f_ks.shape[1])))
        if out.base is not None or out is f_ks:  # no gather happened: own a writable copy
            out = np.array(out)
        out *= spec
        kd = np.broadcast_to(kd, (count,))[:, None]
        if g.all_valid:
            out += kd / np.pi
        else:
            out += kd * g.diffuse_basis[:, 0]
        return out.T

    # --- mpmath reference ------------------------------------------------------------------

    def specular_mp(self, params: ParamValues, geo: MpGeometry) -> mpmath.mpf:
        raise NotImplementedError

    def reference_mp(self, params: ParamValues, wi: Sequence[float], wo: Sequence[float]) -> list:
        """f per channel in mpmath, from the exact float inputs, at the caller's precision."""
        names = ["kd", "ks"] + [p.name for p in FRESNEL_PARAMS[self.fresnel] if p.per_channel]
        count, ch = channels_mp(params, names)
        geo = MpGeometry.of(wi, wo)
        if geo is None:
            return [mpmath.mpf(0)] * count
        spec = self.specular_mp(params, geo)
        out = []
        for c in range(count):
            if self.fresnel == "conductor":
                fres = fresnel_conductor_mp(geo.cos_d, ch["eta"][c], ch["kappa"][c])
            elif self.fresnel == "schlick":
                fres = fresnel_schlick_mp(geo.one_minus_cos_d, ch["F0"][c])
            else:
                fres = fresnel_conductor_mp(geo.cos_d, mpmath.mpf(shared_value(params, "eta")), 0)
            out.append(ch["kd"][c] / mpmath.pi + ch["ks"][c] * fres * spec)
        return out


# ---------------------------------------------------------------------------------------------
# mpmath references


def channels_mp(params: ParamValues, names: Sequence[str]) -> tuple[int, dict[str, list]]:
    """Per-channel parameters as mpf lists broadcast to the common channel count."""
    values = {k: [mpmath.mpf(float(v)) for v in channel_array(params, k)] for k in names}
    count = max(len(v) for v in values.values())
    return count, {k: (v * count if len(v) == 1 else v) for k, v in values.items()}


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

    @classmethod
    def of(cls, wi: Sequence[float], wo: Sequence[float]) -> MpGeometry | None:
        """None below the shared horizon mask."""
        if not (float(wi[2]) > COS_EPSILON and float(wo[2]) > COS_EPSILON):
            return None
        a = [mpmath.mpf(float(x)) for x in wi]
        b = [mpmath.mpf(float(x)) for x in wo]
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
        )


def beckmann_d_mp(tan2_h: mpmath.mpf, m: float) -> mpmath.mpf:
    m2 = mpmath.mpf(_alpha(m)) ** 2
    return mpmath.exp(-tan2_h / m2) * (1 + tan2_h) ** 2 / (mpmath.pi * m2)


def ggx_d_mp(tan2_h: mpmath.mpf, m: float) -> mpmath.mpf:
    m2 = mpmath.mpf(_alpha(m)) ** 2
    cos2 = 1 / (1 + tan2_h)
    return m2 / (mpmath.pi * cos2**2 * (m2 + tan2_h) ** 2)


@lru_cache(maxsize=256)
def _gaussian_norm_mp(m: float, dps: int) -> mpmath.mpf:
    """1 / (2 pi int_0^{pi/2} exp(-(a/m)^2) cos a sin a da), by tanh-sinh quadrature."""
    mm = mpmath.mpf(_alpha(m))
    knots = [mpmath.mpf(0)] + [k * mm for k in (1, 3, 6, 10) if k * mm < mpmath.pi / 2] + [mpmath.pi / 2]
    integral = mpmath.quad(lambda a: mpmath.exp(-((a / mm) ** 2)) * mpmath.cos(a) * mpmath.sin(a), knots)
    return 1 / (2 * mpmath.pi * integral)


def gaussian_norm_mp(m: float) -> mpmath.mpf:
    return _gaussian_norm_mp(float(m), mpmath.mp.dps)


def gaussian_d_mp(tan2_h: mpmath.mpf, m: float) -> mpmath.mpf:
    theta = mpmath.atan(mpmath.sqrt(tan2_h))
    return gaussian_norm_mp(m) * mpmath.exp(-((theta / mpmath.mpf(_alpha(m))) ** 2))


def smith_g1_beckmann_mp(tan2: mpmath.mpf, m: float) -> mpmath.mpf:
    if tan2 == 0:
        return mpmath.mpf(1)
    a = 1 / (mpmath.mpf(_alpha(m)) * mpmath.sqrt(tan2))
    return 2 / (1 + mpmath.erf(a) + mpmath.exp(-a * a) / (a * mpmath.sqrt(mpmath.pi)))


def smith_g1_beckmann_rational_mp(tan2: mpmath.mpf, m: float) -> mpmath.mpf:
    if tan2 == 0:
        return mpmath.mpf(1)
    a = 1 / (mpmath.mpf(_alpha(m)) * mpmath.sqrt(tan2))
    if a >= RATIONAL_G1_CUTOFF:
        return mpmath.mpf(1)
    c = [mpmath.mpf(s) for s in ("3.535", "2.181", "2.276", "2.577")]
    return (c[0] * a + c[1] * a * a) / (1 + c[2] * a + c[3] * a * a)


def smith_g1_ggx_mp(tan2: mpmath.mpf, m: float) -> mpmath.mpf:
    return 2 / (1 + mpmath.sqrt(1 + mpmath.mpf(_alpha(m)) ** 2 * tan2))


def vgroove_g_mp(geo: MpGeometry) -> mpmath.mpf:
    return min(mpmath.mpf(1), 2 * geo.cos_h * geo.cos_o / geo.cos_d, 2 * geo.cos_h * geo.cos_i / geo.cos_d)


DISTRIBUTIONS_MP = {"beckmann": beckmann_d_mp, "ggx": ggx_d_mp, "gaussian": gaussian_d_mp}
SMITH_G1_MP = {
    "beckmann": smith_g1_beckmann_mp,
    "beckmann_rational": smith_g1_beckmann_rational_mp,
    "ggx": smith_g1_ggx_mp,
}
