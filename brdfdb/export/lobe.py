"""The renderer-neutral lobe: the BRDF an exported material evaluates, in our units.

The lobe is the Walter 2007 form (eq. 20) that renderers implement,

    f = kd / pi + ks F(wi.H) D(H) G(wi, wo) / (4 cos theta_i cos theta_o),

with D Beckmann or GGX of roughness alpha (Beckmann's m = Mitsuba's ``alpha``), G separable
Smith (Mitsuba: rational Beckmann G1, exact GGX G1) or height-correlated Smith
(pbrt-v4 ``TrowbridgeReitzDistribution::G``: 1 / (1 + Lambda(wi) + Lambda(wo))), and F the
conductor Fresnel of eta + i k, a dielectric's of a real ior, Schlick's of F0, or 1. It is
evaluated through the registered model of the same form (:meth:`Lobe.model`).

Anisotropy: ``alpha`` is the roughness alpha_u along the lobe's u axis and ``alpha_v`` the one
along v (None: isotropic, alpha_v = alpha); the u axis is turned by ``rotation`` (radians,
counter-clockwise seen from +z) from the sample's tangent +x, as in :mod:`brdfdb.models.tangent`.
An anisotropic lobe is evaluated through ``heitz2014`` (Walter's form with the anisotropic D and
Smith G1 at the projected roughness, Heitz 2014 Sec. 5), an isotropic one through ``walter2007``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from brdfdb.evaluation.data import FitData
from brdfdb.export.facts import heitz_model, lambert_model, walter_model
from brdfdb.geometry import above_horizon
from brdfdb.models.base import Model
from brdfdb.models.distributions import ALPHA_MIN
from brdfdb.models.fresnel import reflectance
from brdfdb.models.masking import ggx_lambda
from brdfdb.models.tangent import canonical_rotation, rotated_xy
from brdfdb.safemath import COS_EPSILON, FloatArray

#: Weights below this are no lobe at all (a fit at its lower bound of 0 returns about 1e-12).
NEGLIGIBLE = 1e-6


def as_tuple(x: ArrayLike, n: int | None = None) -> tuple[float, ...]:
    """A parameter as a tuple of floats (hashable, for frozen dataclasses); a scalar repeated to ``n``."""
    a = np.atleast_1d(np.asarray(x, dtype=np.float64)).reshape(-1)
    if n is not None and a.size == 1:
        a = np.repeat(a, n)
    return tuple(float(v) for v in a)


@dataclass(frozen=True)
class Lobe:
    """kd/pi + ks F D G / (4 cos cos), per channel (see the module notes for each field)."""

    kd: tuple[float, ...]
    ks: tuple[float, ...]
    alpha: float = 0.1
    distribution: str = "ggx"  # "beckmann" | "ggx"
    fresnel: str = "none"  # "conductor" (eta, k) | "dielectric" (ior) | "schlick" (f0) | "none" (F = 1)
    eta: tuple[float, ...] = ()
    k: tuple[float, ...] = ()
    ior: float = 1.5
    f0: tuple[float, ...] = ()
    masking: str = "separable"  # "separable" (Mitsuba, glTF) | "height_correlated" (pbrt-v4)
    alpha_v: float | None = None  # roughness along v; None: isotropic (``alpha`` is alpha_u)
    rotation: float = 0.0  # the u axis's angle from the tangent +x about +z, radians

    @property
    def alpha_u(self) -> float:
        return self.alpha

    @property
    def alphas(self) -> tuple[float, float]:
        """(alpha_u, alpha_v)."""
        return self.alpha, self.alpha if self.alpha_v is None else self.alpha_v

    @property
    def isotropic(self) -> bool:
        au, av = self.alphas
        return au == av

    def canonical(self) -> Lobe:
        """The same BRDF with its rotation in [0, pi/2) (alpha_u and alpha_v swapped for a quarter
        turn, :func:`brdfdb.models.tangent.canonical_rotation`); an isotropic lobe has none."""
        if self.isotropic:
            return replace(self, alpha_v=None, rotation=0.0)
        au, av, r = canonical_rotation(*self.alphas, self.rotation)
        return replace(self, alpha=au, alpha_v=av, rotation=r)

    @property
    def channels(self) -> int:
        return len(self.kd)

    @property
    def has_diffuse(self) -> bool:
        return max(self.kd) > NEGLIGIBLE

    @property
    def has_specular(self) -> bool:
        return max(self.ks) > NEGLIGIBLE

    @property
    def form(self) -> str:
        """``diffuse``, ``specular`` or ``blend``: which construction a target needs."""
        if not self.has_specular:
            return "diffuse"
        return "blend" if self.has_diffuse else "specular"

    def model(self) -> Model:
        """The registered model that evaluates this lobe (separable masking): Lambert for a
        diffuse lobe, else the walter2007 variant of its distribution and Fresnel (F = 1 is
        Schlick with F0 = 1)."""
        if self.form == "diffuse":
            return lambert_model()
        dist = "beckmann" if self.distribution == "beckmann" else "ggx"
        fresnel = {"none": "schlick"}.get(self.fresnel, self.fresnel)
        if not self.isotropic:  # heitz2014 has no dielectric variant: a real ior is a conductor's k = 0
            return heitz_model(dist, {"dielectric": "conductor"}.get(fresnel, fresnel))
        return walter_model(dist, fresnel)

    def model_key(self) -> str:
        """The registry key of :meth:`model`."""
        return self.model().key

    def model_params(self) -> dict[str, Any]:
        """Parameters of :meth:`model` (F = 1 is Schlick with F0 = 1)."""
        if self.form == "diffuse":
            return {"kd": list(self.kd)}
        p: dict[str, Any] = {"kd": list(self.kd), "ks": list(self.ks)}
        if self.isotropic:
            p["m"] = self.alpha
        else:
            au, av = self.alphas
            p.update(alpha_u=au, alpha_v=av, rotation=self.rotation)
        if self.fresnel == "conductor":
            p.update(eta=list(self.eta), kappa=list(self.k))
        elif self.fresnel == "dielectric" and not self.isotropic:
            p.update(eta=[self.ior] * self.channels, kappa=[0.0] * self.channels)
        elif self.fresnel == "dielectric":
            p["eta"] = self.ior
        else:
            p["F0"] = list(self.f0) if self.fresnel == "schlick" else [1.0] * self.channels
        return p

    def fresnel_at(self, cos_d: FloatArray) -> FloatArray:
        """F (N, C) at cos(theta_d) (N,)."""
        c = cos_d[:, None]
        eta = self.ior if self.fresnel == "dielectric" else np.asarray(self.eta)
        f = reflectance(self.fresnel, c, eta=eta, kappa=np.asarray(self.k), f0=np.asarray(self.f0))
        return np.broadcast_to(f, (c.shape[0], self.channels)) if f.shape[1] != self.channels else f

    def normal_reflectance(self) -> FloatArray:
        """F at normal incidence per channel (F0)."""
        return self.fresnel_at(np.ones(1))[0]

    def eval(self, wi: ArrayLike, wo: ArrayLike) -> FloatArray:
        """f (N, C) in sr^-1, 0 below the horizon: the registered model, pbrt-v4's masking applied."""
        wi = np.asarray(wi, dtype=np.float64).reshape(-1, 3)
        wo = np.asarray(wo, dtype=np.float64).reshape(-1, 3)
        model = self.model()
        return self._finish(model.eval(self.model_params(), wi, wo), wi, wo)

    def eval_data(self, d: FitData) -> FloatArray:
        """:meth:`eval` at a data set's samples, through its cached geometry (searches call this)."""
        model = self.model()
        return self._finish(model.eval_prepared(self.model_params(), d.geometry(model)),
                            d.wi, d.wo)

    def _finish(self, f: FloatArray, wi: FloatArray, wo: FloatArray) -> FloatArray:
        f = np.broadcast_to(f, (wi.shape[0], self.channels)).copy()
        if self.masking == "height_correlated" and self.has_specular:
            diffuse = np.asarray(self.kd) / np.pi
            ratio = _height_correlated_ratio(wi, wo, *self.alphas, self.rotation)
            f = diffuse + (f - diffuse) * ratio[:, None]
            f = np.where(above_horizon(wi, wo)[:, None], f, 0.0)
        return f


def _ggx_lambda(w: FloatArray, alpha_u: float, alpha_v: float, rotation: float) -> FloatArray:
    """Smith Lambda of GGX, (sqrt(1 + (alpha_u^2 w_u^2 + alpha_v^2 w_v^2) / w_z^2) - 1) / 2 (pbrt-v4
    ``TrowbridgeReitzDistribution::Lambda``; the isotropic form at the projected roughness, Heitz
    2014 Sec. 5)."""
    z2 = np.maximum(w[:, 2] ** 2, COS_EPSILON)
    au, av = max(alpha_u, ALPHA_MIN), max(alpha_v, ALPHA_MIN)
    if au == av:  # the isotropic form, rounded as before anisotropy existed (same files written)
        return ggx_lambda((w[:, 0] ** 2 + w[:, 1] ** 2) / z2, au)
    wu, wv = rotated_xy(w, rotation)
    return ggx_lambda(((au * wu) ** 2 + (av * wv) ** 2) / z2, 1.0)


def _height_correlated_ratio(wi: FloatArray, wo: FloatArray, alpha_u: float, alpha_v: float,
                             rotation: float) -> FloatArray:
    """G_pbrt / G_separable = (1 + Li)(1 + Lo) / (1 + Li + Lo) for GGX (G1 = 1 / (1 + Lambda))."""
    li, lo = _ggx_lambda(wi, alpha_u, alpha_v, rotation), _ggx_lambda(wo, alpha_u, alpha_v, rotation)
    return (1.0 + li) * (1.0 + lo) / (1.0 + li + lo)


#: Turns (radians) closer than this to 0 or a quarter turn are none: a quarter turn is the swap
#: of alpha_u and alpha_v that the canonical lobe has made already.
ROTATION_TOL = 1e-9


def shape_rotation(lobe: Lobe) -> float:
    """The turn (radians) the shape's tangent (dp_du) needs about its normal for the canonical
    lobe, or 0 (the targets that take the anisotropy's frame from the shape: Mitsuba, pbrt-v4)."""
    lobe = lobe.canonical()
    if lobe.isotropic or lobe.form == "diffuse" or lobe.rotation < ROTATION_TOL:
        return 0.0
    return lobe.rotation if 0.5 * np.pi - lobe.rotation >= ROTATION_TOL else 0.0
