"""The shared machinery of the microfacet models: cached geometry, parameters and evaluation.

References
----------
R. L. Cook, K. E. Torrance, "A Reflectance Model for Computer Graphics", ACM TOG 1(1), 1982.
B. Walter, S. R. Marschner, H. Li, K. E. Torrance, "Microfacet Models for Refraction through
Rough Surfaces", EGSR 2007, eq. (20): f = F D G / (4 cos theta_i cos theta_o).

The pieces live in their own modules: D in :mod:`brdfdb.models.distributions`, G in
:mod:`brdfdb.models.masking`, F in :mod:`brdfdb.models.fresnel`, the mpmath references in
:mod:`brdfdb.models.reference`. Every D and G is written in tan^2(theta) formed from the
*unnormalised* half vector h = wi + wo as (h_x^2 + h_y^2) / h_z^2 (and of each direction as
(x^2 + y^2) / z^2): floating-point addition is correctly rounded, so this keeps full relative
accuracy even at a sharp peak (m = 1e-4), where the cosine of the normalised half vector would
lose it.

Speed: the fitter evaluates about 1.5 million direction pairs per call. Everything that does
not depend on parameters is cached in :class:`MicrofacetGeometry`; D is evaluated on the
unique tan^2(theta_h) values and Fresnel on the unique cos(theta_d) values of the set (the MERL
grid has about 21,000 and 7,900 of them) and gathered back.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from functools import cached_property
from typing import ClassVar

import mpmath
import numpy as np
from numpy.typing import ArrayLike

from brdfdb.models.base import Geometry, LinearForm, Model, Param, ParamValues, UniqueLut
from brdfdb.models.channel_values import per_channel, shared
from brdfdb.models.diffuse import KD_SPECULAR
from brdfdb.models.distributions import ALPHA_MIN
from brdfdb.models.fresnel import reflectance
from brdfdb.models.reference import MpGeometry, channels_mp, reflectance_mp
from brdfdb.safemath import FloatArray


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

KD = KD_SPECULAR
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


def fresnel_on(kind: str, params: ParamValues, x: FloatArray) -> FloatArray:
    """F of the given kind for per-channel parameters: shape (C, len(x)).

    x is cos(theta_d), except for ``schlick``, which takes 1 - cos(theta_d) (formed without
    cancellation, :attr:`MicrofacetGeometry.one_minus_cos_d`).
    """
    c = x[None, :]
    if kind == "conductor":
        return reflectance(kind, c, eta=per_channel(params, "eta")[:, None],
                           kappa=per_channel(params, "kappa")[:, None])
    if kind == "schlick":
        return reflectance(kind, c, one_minus_cos=c, f0=per_channel(params, "F0")[:, None])
    return reflectance(kind, c, eta=shared(params, "eta")) * np.ones((1, 1))


SchlickShapes = Callable[[ParamValues, FloatArray], tuple[float, FloatArray, FloatArray]]


def schlick_form(g: MicrofacetGeometry, scale: FloatArray, q: FloatArray, inverse: np.ndarray | None,
                 shapes: SchlickShapes, per_pair: bool = False) -> LinearForm:
    """ks F S with Schlick's F as a form linear in (kd, a, b) = (kd, ks F0, ks (1 - F0)).

    Schlick 1994 eq. (15): ks F = ks F0 + ks (1 - F0) (1 - c)^5, so f = kd (mask/pi) + a S +
    b S (1 - c)^5 with S = shape(q) * scale (``shapes`` gives (1, shape, shape)); c = cos theta_d.
    The bounds ks in [0, 1], F0 in [0, 1] map onto a, b >= 0, a + b <= 1; ks = a + b and
    F0 = a / (a + b) come back exactly (F0 is undetermined at ks = 0 and reported as 0 there).
    """
    def to_params(a: np.ndarray) -> dict[str, np.ndarray]:
        ks = a[..., 1] + a[..., 2]
        f0 = np.divide(a[..., 1], ks, out=np.zeros_like(ks), where=ks > 0)
        return {"kd": a[..., 0], "ks": ks, "F0": f0}

    def coefficients(v: Mapping[str, np.ndarray]) -> np.ndarray:
        ks, f0 = np.asarray(v["ks"], np.float64), np.asarray(v["F0"], np.float64)
        return np.stack([np.asarray(v["kd"], np.float64), ks * f0, ks * (1.0 - f0)], axis=-1)

    return LinearForm(names=("kd", "a", "b"), replaces=("kd", "ks", "F0"), lower=(KD.lower, 0.0, 0.0),
                      upper=(KD.upper, KS.upper, KS.upper), q=q, inverse=inverse,
                      h=np.column_stack([g.diffuse_basis[:, 0], scale, scale * g.one_minus_cos_d**5]),
                      shapes=shapes, to_params=to_params, coefficients=coefficients,
                      rows=((0.0, 1.0, 1.0),), limits=(KS.upper,), per_pair=per_pair)


class MicrofacetModel(Model):
    """f = kd/pi + ks F(cos_d) S, with S the channel-free part D G / (denominator).

    Subclasses give :meth:`specular` (S per pair, 0 where masked) and ``fresnel``.
    """

    category: ClassVar[str] = "simulation"
    specular_lobe: ClassVar[str] = "microfacet"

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

    def linear_form(self, geom: Geometry) -> LinearForm | None:
        """Schlick variants: :func:`schlick_form` with S = :meth:`specular` per pair (q is the pair
        index: the shape parameters act on the whole direction pair), so the search leaves out F0.
        Models whose S depends on one grouped quantity give a grouped form instead."""
        if self.fresnel != "schlick":
            return None
        g = self._geom(geom)

        def shapes(params: ParamValues, q: np.ndarray) -> tuple[float, FloatArray, FloatArray]:
            spec = self.specular(params, g)
            return 1.0, spec, spec

        return schlick_form(g, g.mask.astype(np.float64), np.arange(g.n, dtype=np.float64), None, shapes,
                            per_pair=True)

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
        f_ks = fresnel_on(self.fresnel, params, lut.values) * per_channel(params, "ks")[:, None]
        kd = per_channel(params, "kd")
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
                fres = reflectance_mp("conductor", geo, eta=ch["eta"][c], kappa=ch["kappa"][c])
            elif self.fresnel == "dielectric":
                fres = reflectance_mp("dielectric", geo, eta=shared(params, "eta"))
            else:
                fres = reflectance_mp(self.fresnel, geo, f0=ch["F0"][c])
            out.append(ch["kd"][c] / mpmath.pi + ch["ks"][c] * fres * spec)
        return out


