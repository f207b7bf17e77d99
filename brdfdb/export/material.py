"""The renderer-neutral description of an exported material, and how it is made from a fit.

An export starts from one stored fit and ends as one :class:`ExportMaterial`: a :class:`Lobe`
(the BRDF the target will actually evaluate, in our units), what kind of material it is
(diffuse, conductor or dielectric, decided from the fit and stated), which construction the
target needs (diffuse, specular or a blend of the two), the provenance (measurement, fit, model,
metric), every approximation made on the way, and the error of the exported material against
the measurement under the default metric (Ngan et al. 2005 cosine-weighted L2,
:mod:`brdfdb.fit.metrics`), next to the source fit's own error on the same samples, so a user
can see what the conversion cost.

The lobe is the Walter 2007 form (eq. 20) that renderers implement,

    f = kd / pi + ks F(wi.H) D(H) G(wi, wo) / (4 cos theta_i cos theta_o),

with D Beckmann or GGX of roughness alpha (Beckmann's m = Mitsuba's ``alpha``), G separable
Smith (Mitsuba: rational Beckmann G1, exact GGX G1) or height-correlated Smith
(pbrt-v4 ``TrowbridgeReitzDistribution::G``: 1 / (1 + Lambda(wi) + Lambda(wo))), and F the
conductor Fresnel of eta + i k, a dielectric's of a real ior, Schlick's of F0, or 1.

Conversions (DESIGN.md, Models; the export issue):

* ``walter2007`` fits map one to one; ``beckmann_exact`` loses only its masking form (up to
  0.6 % in G1 G1, stated).
* A target that has only GGX (pbrt-v4, glTF, MaterialX, USD) gets a GGX lobe *refitted* to the
  stored samples through :func:`brdfdb.fit.fit`, never a formula from Beckmann.
* Any other model (Cook-Torrance, Blinn-Phong, Phong) is refitted likewise; with ``direct``
  the map is by formula instead: Blinn-Phong n -> Beckmann alpha = sqrt(2 / (n + 2)) (Walter
  2007, Sec. 5.2), Cook-Torrance published ks -> 4 ks (the pi-denominator form is four times the
  Walter form), V-groove G -> Smith, Gaussian D -> Beckmann of the same m.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from brdfdb.errors import BrdfdbError
from brdfdb.fit.data import FitData, prepare_data
from brdfdb.fit.metrics import DEFAULT_METRIC, get_metric, metric_error
from brdfdb.measurement import Measurement
from brdfdb.models import get_model
from brdfdb.models.base import Model
from brdfdb.models.fresnel import fresnel_conductor, fresnel_dielectric, fresnel_schlick, normal_incidence
from brdfdb.models.microfacet import ALPHA_MIN
from brdfdb.records import FitRecord
from brdfdb.safemath import COS_EPSILON, FloatArray

#: A conductor fit whose extinction stays below this in every channel (and eta >= 1) is a
#: dielectric: kappa = 0.1 changes F at normal incidence of eta = 1.5 by under 0.25 percentage points.
DIELECTRIC_KAPPA_MAX = 0.1
#: A Schlick F0 at or below this (mean over channels) is a dielectric's: dielectrics have F0
#: 0.02-0.08, metals 0.5-1 (Real-Time Rendering, 4th ed., Table 9.2).
DIELECTRIC_F0_MAX = 0.15
#: The export gate: an exported material whose error exceeds the source fit's by more than this
#: factor is refused (unless --force), as is one no better than black (error >= the data RMS) ...
GATE_FACTOR = 1.5
#: ... except when the excess is below this share of the data RMS (a difference at noise level,
#: e.g. against a near-perfect fit of noise-free data).
GATE_FLOOR = 0.02
#: Weights below this are no lobe at all (a fit at its lower bound of 0 returns about 1e-12).
NEGLIGIBLE = 1e-6

#: Distributions each target can express.
TARGET_DISTRIBUTIONS: dict[str, tuple[str, ...]] = {
    "mitsuba": ("beckmann", "ggx"), "json": ("beckmann", "ggx"), "pbrt": ("ggx",),
    "gltf": ("ggx",), "materialx": ("ggx",), "usd": ("ggx",),
}
#: Targets whose materials are a metallic-roughness parameter set (glTF 2.0 style). Their
#: Fresnel is Schlick's, so they get a Schlick GGX lobe (``walter2007:ggx_schlick``).
PBR_TARGETS = ("gltf", "materialx", "usd")


def _tup(x: ArrayLike, n: int | None = None) -> tuple[float, ...]:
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

    def diffuse_only(self) -> Lobe:
        return replace(self, ks=(0.0,) * self.channels)

    def model_key(self) -> str:
        """The registered model that evaluates this lobe (separable masking)."""
        if self.form == "diffuse":
            return "lambert1760:default"
        stem = "beckmann" if self.distribution == "beckmann" else "ggx"
        fres = {"none": "schlick"}.get(self.fresnel, self.fresnel)
        return f"walter2007:{stem}_{fres}"

    def model_params(self) -> dict[str, Any]:
        """Parameters of :meth:`model_key` (F = 1 is Schlick with F0 = 1)."""
        if self.form == "diffuse":
            return {"kd": list(self.kd)}
        p: dict[str, Any] = {"kd": list(self.kd), "ks": list(self.ks), "m": self.alpha}
        if self.fresnel == "conductor":
            p.update(eta=list(self.eta), kappa=list(self.k))
        elif self.fresnel == "dielectric":
            p["eta"] = self.ior
        else:
            p["F0"] = list(self.f0) if self.fresnel == "schlick" else [1.0] * self.channels
        return p

    def fresnel_at(self, cos_d: FloatArray) -> FloatArray:
        """F (N, C) at cos(theta_d) (N,)."""
        c = cos_d[:, None]
        if self.fresnel == "conductor":
            return fresnel_conductor(c, np.asarray(self.eta), np.asarray(self.k))
        if self.fresnel == "dielectric":
            return np.broadcast_to(fresnel_dielectric(c, self.ior), (c.shape[0], self.channels))
        if self.fresnel == "schlick":
            return fresnel_schlick(c, np.asarray(self.f0))
        return np.ones((c.shape[0], self.channels))

    def normal_reflectance(self) -> FloatArray:
        """F at normal incidence per channel (F0)."""
        return self.fresnel_at(np.ones(1))[0]

    def eval(self, wi: ArrayLike, wo: ArrayLike) -> FloatArray:
        """f (N, C) in sr^-1, 0 below the horizon: the registered model, pbrt-v4's masking applied."""
        wi = np.asarray(wi, dtype=np.float64).reshape(-1, 3)
        wo = np.asarray(wo, dtype=np.float64).reshape(-1, 3)
        model = resolve_model(self.model_key())
        return self._finish(model.eval(self.model_params(), wi, wo), wi, wo)

    def eval_data(self, d: FitData) -> FloatArray:
        """:meth:`eval` at a data set's samples, through its cached geometry (searches call this)."""
        model = resolve_model(self.model_key())
        return self._finish(model.eval_prepared(self.model_params(), d.geometry(model)),
                            d.wi, d.wo)

    def _finish(self, f: FloatArray, wi: FloatArray, wo: FloatArray) -> FloatArray:
        f = np.broadcast_to(f, (wi.shape[0], self.channels)).copy()
        if self.masking == "height_correlated" and self.has_specular:
            diffuse = np.asarray(self.kd) / np.pi
            f = diffuse + (f - diffuse) * _height_correlated_ratio(wi, wo, self.alpha)[:, None]
            f = np.where(((wi[:, 2] > COS_EPSILON) & (wo[:, 2] > COS_EPSILON))[:, None], f, 0.0)
        return f


def _ggx_lambda(w: FloatArray, alpha: float) -> FloatArray:
    """Smith Lambda of GGX, (sqrt(1 + alpha^2 tan^2) - 1) / 2 (pbrt-v4 ``TrowbridgeReitzDistribution``)."""
    z2 = np.maximum(w[:, 2] ** 2, COS_EPSILON)
    tan2 = (w[:, 0] ** 2 + w[:, 1] ** 2) / z2
    return 0.5 * (np.sqrt(1.0 + alpha * alpha * tan2) - 1.0)


def _height_correlated_ratio(wi: FloatArray, wo: FloatArray, alpha: float) -> FloatArray:
    """G_pbrt / G_separable = (1 + Li)(1 + Lo) / (1 + Li + Lo) for GGX (G1 = 1 / (1 + Lambda))."""
    a = max(alpha, ALPHA_MIN)
    li, lo = _ggx_lambda(wi, a), _ggx_lambda(wo, a)
    return (1.0 + li) * (1.0 + lo) / (1.0 + li + lo)


@dataclass
class ExportMaterial:
    """One exported material: the lobe a target evaluates, its kind, provenance and cost."""

    name: str  # measurement name
    target: str
    lobe: Lobe
    kind: str  # "diffuse" | "conductor" | "dielectric"
    decision: str  # one sentence: why this kind
    source_model: str  # the stored fit's model key ("simplified" when the scene tool made it)
    fit: dict[str, Any]  # the stored fit's record (id, metric, error, params, estimates ...)
    provenance: dict[str, Any]  # measurement: name, file, format, sha256, description, channels
    approximations: list[str] = field(default_factory=list)
    refit: dict[str, Any] | None = None  # the refit's record when a GGX lobe was refitted
    metric: str = DEFAULT_METRIC
    error: float = float("nan")  # exported material vs measurement, under ``metric``
    source_error: float = float("nan")  # the source fit vs the same samples, same metric
    data_rms: float = float("nan")  # weighted RMS of f cos(theta_i) of the data: scale of ``error``
    pbr: PbrParams | None = None  # metallic-roughness parameters (glTF, MaterialX)
    notes: list[str] = field(default_factory=list)  # target-specific statements (form written)
    own: Any = None  # what the target evaluates: a Lobe, PbrParams or usd.PreviewSurface
    reference: str = ""  # the BRDF the error was evaluated with
    warnings: list[str] = field(default_factory=list)  # export-gate problems written anyway (--force)

    @property
    def form(self) -> str:
        return self.lobe.form

    def summary_lines(self) -> list[str]:
        """Plain lines every target writes as a comment or metadata."""
        lines = [
            f"brdfdb export of material {self.name!r} (source {self.provenance.get('file_name', '?')}, "
            f"sha256 {self.provenance.get('sha256', '')[:16]})",
            f"fit: {self.source_model} under metric {self.fit.get('metric', '?')}; kind: {self.kind} "
            f"({self.decision}); form: {self.form}",
            f"error under {self.metric} (Ngan 2005 cosine-weighted L2, sr^-1): exported {self.error:.6g}, "
            f"source fit {self.source_error:.6g}, data RMS {self.data_rms:.6g}",
        ]
        lines += [f"approximation: {a}" for a in self.approximations] or ["approximation: none"]
        lines += [f"note: {n}" for n in self.notes]
        return lines

    def to_dict(self) -> dict[str, Any]:
        """Everything, JSON-ready (the JSON target and the other targets' metadata)."""
        from dataclasses import asdict

        out = {k: v for k, v in asdict(self).items() if k not in ("lobe", "pbr", "own")}
        out["lobe"] = asdict(self.lobe) | {"form": self.form, "model": self.lobe.model_key(),
                                           "model_params": self.lobe.model_params()}
        out["pbr"] = None if self.pbr is None else asdict(self.pbr)
        out["own"] = None if self.own is None or isinstance(self.own, Lobe) else \
            {"type": type(self.own).__name__, **asdict(self.own)}
        return out


# ---------------------------------------------------------------------------------------------
# glTF 2.0 metallic-roughness (the parameter set of glTF, MaterialX and USD targets)


@dataclass(frozen=True)
class PbrParams:
    """glTF 2.0 metallic-roughness + KHR_materials_ior + KHR_materials_specular.

    ``roughness`` is the perceptual roughness: alpha_GGX = roughness^2 (glTF 2.0 spec,
    Appendix B; MaterialX standard_surface/OpenPBR ``specular_roughness`` and UsdPreviewSurface
    ``roughness`` use the same square).
    """

    base_color: tuple[float, float, float]
    metallic: float
    roughness: float
    ior: float = 1.5
    specular: float = 1.0  # KHR_materials_specular specularFactor
    specular_color: tuple[float, float, float] = (1.0, 1.0, 1.0)  # specularColorFactor

    def eval(self, wi: ArrayLike, wo: ArrayLike) -> FloatArray:
        """The glTF 2.0 BRDF (Appendix B with KHR_materials_ior/specular), (N, 3).

        f = mix(dielectric, metal, metallic); metal = specular_brdf * schlick(base_color);
        dielectric = fresnel_mix: (1 - w max(F)) base_color/pi + w F specular_brdf, with
        F = f0 + (1 - f0)(1 - |V.H|)^5, f0 = min(((ior-1)/(ior+1))^2 specular_color, 1),
        w = specular; specular_brdf = D_GGX G_Smith / (4 |N.L| |N.V|), alpha = roughness^2.
        """
        alpha = max(self.roughness**2, ALPHA_MIN)
        base = np.asarray(self.base_color)
        spec = Lobe(kd=(0.0,) * 3, ks=(1.0,) * 3, alpha=alpha, distribution="ggx", fresnel="none")
        wi = np.asarray(wi, dtype=np.float64).reshape(-1, 3)
        wo = np.asarray(wo, dtype=np.float64).reshape(-1, 3)
        s = spec.eval(wi, wo)  # D G / (4 cos cos), the same in every channel
        h = wi + wo
        c = np.clip(np.einsum("ij,ij->i", wo, h) / np.maximum(np.linalg.norm(h, axis=1), 1e-300), 0, 1)
        f0 = np.minimum(normal_incidence(self.ior) * np.asarray(self.specular_color), 1.0)
        fd = fresnel_schlick(c[:, None], f0)
        ok = (wi[:, 2] > COS_EPSILON) & (wo[:, 2] > COS_EPSILON)
        w = self.specular
        dielectric = (1.0 - w * fd.max(axis=1, keepdims=True)) * base / np.pi + w * fd * s
        metal = fresnel_schlick(c[:, None], base) * s
        f = (1.0 - self.metallic) * dielectric + self.metallic * metal
        return np.where(ok[:, None], f, 0.0)


def pbr_from_lobe(lobe: Lobe, kind: str) -> tuple[PbrParams, list[str]]:
    """Metallic-roughness parameters of a Schlick GGX lobe, and what that approximates.

    Metal: base colour = ks F0 (exact for ks = 1). Dielectric: specular weight w = max ks,
    f0 = ks F0 / w through ior = (1 + sqrt f0max)/(1 - sqrt f0max) and specular colour
    f0 / f0max (exact for grey ks), base colour kd / (1 - w f0max) (glTF darkens the diffuse by
    1 - w max F; exact at normal incidence only).
    """
    notes = []
    rough = float(np.sqrt(max(lobe.alpha, 0.0)))
    kd, ks = np.asarray(_tup(lobe.kd, 3)[:3]), np.asarray(_tup(lobe.ks, 3)[:3])
    f0 = np.asarray(_tup(lobe.f0, 3)[:3]) if lobe.fresnel == "schlick" else lobe.normal_reflectance()[:3]
    if lobe.fresnel != "schlick" and lobe.has_specular:
        notes.append("Fresnel of the fit replaced by Schlick's of the same F0 (glTF's only Fresnel)")
    if kind == "conductor":
        if np.ptp(ks) > 1e-6 or abs(ks.max() - 1.0) > 1e-6:
            notes.append("metal: base colour = ks F0, so F tends to 1 at grazing angles, the fit's ks F "
                         "to ks")
        if lobe.has_diffuse:
            notes.append("metal: the fit's diffuse term kd is dropped (a glTF metal has none)")
        return PbrParams(_rgb(np.clip(ks * f0, 0.0, 1.0)), 1.0, rough), notes
    w = float(ks.max())
    f0c = np.clip(ks * f0 / w, 0.0, 0.9999) if w > 0 else np.full(3, 0.04)
    f0max = float(f0c.max())
    ior = float((1.0 + np.sqrt(f0max)) / (1.0 - np.sqrt(f0max))) if f0max > 0 else 1.0
    spec_color = f0c / f0max if f0max > 0 else np.ones(3)
    if np.ptp(ks) > 1e-6:
        notes.append("dielectric: per-channel ks carried by the specular colour at normal incidence; "
                     "the grazing reflectance is the specular factor (max ks) in every channel")
    base = np.clip(kd / max(1.0 - w * f0max, 1e-6), 0.0, 1.0)
    if lobe.has_diffuse:
        notes.append("dielectric: glTF darkens the diffuse by (1 - specular F); base colour = "
                     "kd / (1 - specular F0), exact at normal incidence only")
    return PbrParams(_rgb(base), 0.0, rough, ior, w, _rgb(spec_color)), notes


def _rgb(a: ArrayLike) -> tuple[float, float, float]:
    v = _tup(a, 3)
    return (v[0], v[1], v[2])


# ---------------------------------------------------------------------------------------------
# From a stored fit to a lobe


def lobe_from_params(model: str, params: dict[str, Any], channels: int) -> tuple[Lobe, list[str]] | None:
    """The lobe of a fit whose model maps one to one (walter2007, lambert1760), else None."""
    name, _, variant = model.partition(":")
    kd = _tup(params.get("kd", 0.0), channels)
    if name == "lambert1760":
        return Lobe(kd=kd, ks=(0.0,) * channels), []
    if name != "walter2007":
        return None
    stem, _, fres = variant.rpartition("_")
    approx = []
    if stem == "beckmann_exact":
        approx.append("exact erf Smith-Beckmann masking written as the rational Smith G1 renderers use "
                      "(up to 0.6 % in G1 G1)")
    lobe = Lobe(kd=kd, ks=_tup(params["ks"], channels), alpha=float(params["m"]),
                distribution="ggx" if stem == "ggx" else "beckmann", fresnel=fres)
    if fres == "conductor":
        lobe = replace(lobe, eta=_tup(params["eta"], channels), k=_tup(params["kappa"], channels))
    elif fres == "dielectric":
        lobe = replace(lobe, ior=float(params["eta"]))
    else:
        lobe = replace(lobe, f0=_tup(params["F0"], channels))
    return lobe, approx


def lobe_direct(model: str, params: dict[str, Any], channels: int) -> tuple[Lobe, list[str]]:
    """A lobe by formula from models that do not map one to one (asked for with ``direct``)."""
    mapped = lobe_from_params(model, params, channels)
    if mapped is not None:
        return mapped
    name, _, variant = model.partition(":")
    kd, ks = _tup(params.get("kd", 0.0), channels), np.asarray(_tup(params.get("ks", 0.0), channels))
    if name in ("blinn1977", "phong1975"):
        n = float(params["n"])
        approx = []
        if name == "phong1975":
            n, approx = 4.0 * n, ["Phong (R.V)^n read as Blinn-Phong (N.H)^(4n) (same highlight width)"]
        alpha = float(np.sqrt(2.0 / (n + 2.0)))
        # D_Beckmann(alpha) ~ (n + 2)/(2 pi) (N.H)^n; matched at normal incidence, where 4 cos cos = 4
        scale = 8.0 * np.pi / (n + 2.0) if variant == "classic" else (n + 8.0) / (n + 2.0)
        approx += [f"Blinn-Phong exponent n = {n:g} mapped to Beckmann alpha = sqrt(2/(n+2)) = {alpha:.4g} "
                   "(Walter 2007, Sec. 5.2); ks matched at normal incidence; Fresnel taken as 1"]
        return Lobe(kd=kd, ks=_tup(ks * scale), alpha=alpha, distribution="beckmann", fresnel="none"), approx
    if name == "cook_torrance1982":
        published = not variant.startswith("walter_")
        dist = variant.removeprefix("walter_").split("_")[0]
        approx = ["V-groove masking replaced by Smith masking"]
        if dist == "gaussian":
            approx.append("Gaussian D replaced by Beckmann D of the same m")
        lobe = Lobe(kd=kd, ks=_tup(ks * (4.0 if published else 1.0)), alpha=float(params["m"]),
                    distribution="beckmann",
                    fresnel="schlick" if variant.endswith("schlick") else "conductor")
        if lobe.fresnel == "conductor":
            lobe = replace(lobe, eta=_tup(params["eta"], channels), k=_tup(params["kappa"], channels))
        else:
            lobe = replace(lobe, f0=_tup(params["F0"], channels))
        if published:
            approx.append("published ks (pi denominator) written as 4 ks (Walter 2007 normalisation)")
        return lobe, approx
    raise BrdfdbError(f"no direct map from model {model!r} to a renderer lobe; export without --direct "
                      "(refits a walter2007 lobe)")


def decide_kind(lobe: Lobe) -> tuple[str, str]:
    """Conductor or dielectric (or diffuse), decided from the fit's Fresnel, with the reason."""
    if not lobe.has_specular:
        return "diffuse", "no specular lobe (ks = 0)"
    if lobe.fresnel == "dielectric":
        return "dielectric", f"dielectric Fresnel, ior {lobe.ior:.4g}"
    if lobe.fresnel == "conductor":
        kmax, emin = max(lobe.k), min(lobe.eta)
        if kmax <= DIELECTRIC_KAPPA_MAX and emin >= 1.0:
            return "dielectric", (f"kappa <= {kmax:.3g} (at most {DIELECTRIC_KAPPA_MAX:g}) and eta >= 1 "
                                  "in every channel")
        return "conductor", f"kappa up to {kmax:.3g}, eta from {emin:.3g}"
    if lobe.fresnel == "schlick":
        f0 = float(np.mean(lobe.f0))
        if f0 <= DIELECTRIC_F0_MAX:
            return "dielectric", f"Schlick F0 mean {f0:.3g} <= {DIELECTRIC_F0_MAX:g}"
        return "conductor", f"Schlick F0 mean {f0:.3g} > {DIELECTRIC_F0_MAX:g}"
    if lobe.has_diffuse:
        return "dielectric", "no Fresnel in the fit and a diffuse term: a coated (plastic-like) surface"
    return "conductor", "no Fresnel in the fit and no diffuse term: a metal-like surface"


# ---------------------------------------------------------------------------------------------
# Errors against the measurement


class Samples:
    """The measurement's samples as the fitter sees them, for errors under one metric."""

    def __init__(self, m: Measurement, bands: str | None = None, max_theta_deg: float | None = None,
                 metric: str = DEFAULT_METRIC) -> None:
        kwargs = {} if max_theta_deg is None else {"max_theta_deg": max_theta_deg}
        self.data: FitData = prepare_data(m, bands, **kwargs)
        self.metric = get_metric(metric)
        self.scales = self.data.scales()

    @property
    def rms(self) -> float:
        return self.scales.rms_fc

    def error(self, f: FloatArray) -> float:
        d = self.data
        if f.shape[1] != d.y.shape[1]:
            raise BrdfdbError(f"{d.name}: exported material has {f.shape[1]} channels, data {d.y.shape[1]}")
        return metric_error(self.metric, f, d.y, d.cos_i, d.w_valid, self.scales)

    def error_of(self, evaluate: Any) -> float:
        """Error of any evaluator ``(wi, wo) -> (N, C)``."""
        return self.error(evaluate(self.data.wi, self.data.wo))

    def subset(self, rows: np.ndarray) -> Samples:
        """The same metric and scales on a subset of the samples (for a search)."""
        out = Samples.__new__(Samples)
        out.data, out.metric, out.scales = self.data.take(rows), self.metric, self.scales
        return out

    def residuals_of(self, obj: Any) -> FloatArray:
        """Residuals r whose sum of squares is the squared error of ``obj`` (for least squares)."""
        d = self.data
        f = obj.eval_data(d) if hasattr(obj, "eval_data") else obj.eval(d.wi, d.wo)
        r = self.metric.transform(f, d.cos_i, self.scales) - self.metric.transform(d.y, d.cos_i, self.scales)
        wv = d.w_valid
        out = np.sqrt(wv / max(float(np.sum(wv)), 1e-300)) * r
        return np.where(np.isfinite(out), out, 1e3).reshape(-1)

    def error_of_obj(self, obj: Any) -> float:
        """Error of a material object with ``eval(wi, wo)``."""
        return self.error_of(obj.eval)

    def source_error(self, model: str, params: dict[str, Any]) -> float:
        """Error of the stored fit itself, through the model registry."""
        return self.error(resolve_model(model).eval(params, self.data.wi, self.data.wo))


def resolve_model(key: str) -> Model:
    """A model from the registry; walter2007 straight from its module until it is registered."""
    try:
        return get_model(key)
    except BrdfdbError:
        name, _, variant = key.partition(":")
        if name != "walter2007":
            raise
        from brdfdb.models import walter2007

        for cls in walter2007.VARIANTS:
            if cls.variant == variant:
                return cls()
        raise


# ---------------------------------------------------------------------------------------------
# The export of one stored fit


def choose_fit(records: list[FitRecord] | list[dict[str, Any]], name: str,
               model: str | None) -> dict[str, Any]:
    """The fit to export: of ``model`` (an alias, key or model name, as ``fit --models`` takes),
    else the first by :func:`brdfdb.fit.select.rank` (the default metric) among the fits an RGB
    target can take (colour fits), so that errors are only compared between fits on the same
    channels. Records may be given in their JSON form: the chosen one is returned as given, a
    FitRecord as its JSON form with its id (:func:`record_dict`)."""
    from brdfdb.fit.select import rank

    typed = [FitRecord.of(r) for r in records]
    given = {id(t): r for t, r in zip(typed, records, strict=True)}
    if not typed:
        raise BrdfdbError(f"{name!r} has no fits; run 'brdfdb fit {name} --models MODEL' first")
    if model is not None:
        hits = _fits_of(typed, model)
        if not hits:
            import difflib

            have = sorted({r.model for r in typed})
            close = difflib.get_close_matches(model, have, n=3, cutoff=0.3)
            hint = f" (closest: {', '.join(close)})" if close else ""
            raise BrdfdbError(f"{name!r} has no fit of model {model!r}{_resolved(model)}{hint}; "
                              f"its fits: {', '.join(have)}")
        typed = hits
    usable = [r for r in typed if _exportable(record_dict(r))]
    if not usable:
        fit_channels(record_dict(typed[0]), name)  # raises the reason (spectral bands or channel count)
    ranked = rank(usable, DEFAULT_METRIC)
    chosen = ranked[0] if ranked else usable[0]
    original = given[id(chosen)]
    return record_dict(chosen) if isinstance(original, FitRecord) else original


def record_dict(record: FitRecord) -> dict[str, Any]:
    """A stored fit as the exporter reads it: its JSON record, with its id."""
    return {"id": record.id, **record.to_json()}


def _resolved(model: str) -> str:
    """`` (key)`` when the registry resolves an alias to another key, else empty."""
    from brdfdb.fit.batch import resolve_models

    try:
        keys = resolve_models(model)
    except BrdfdbError:
        return ""
    return f" ({', '.join(keys)})" if keys != [model.strip()] else ""


def _fits_of(records: list[FitRecord], model: str) -> list[FitRecord]:
    """Records of a model given as a module name (every variant) or anything the registry's
    resolver takes (:func:`brdfdb.fit.batch.resolve_models`: aliases and keys)."""
    from brdfdb.fit.batch import resolve_models

    by_name = [r for r in records if model.strip() == r.model.partition(":")[0]]
    if by_name:
        return by_name
    try:
        keys = set(resolve_models(model))
    except BrdfdbError:
        keys = {model.strip()}
    return [r for r in records if r.model in keys]


def _exportable(record: dict[str, Any]) -> bool:
    """A colour fit (no spectral bands) with 1 or 3 channels: what RGB renderers take."""
    try:
        fit_channels(record, "")
    except BrdfdbError:
        return False
    return True


def fit_channels(record: dict[str, Any], name: str) -> int:
    """Channel count of a colour fit; a fit on spectral bands cannot be exported to RGB renderers."""
    if record.get("bands"):
        raise BrdfdbError(f"{name!r}: the {record['model']} fit is on spectral bands {record['bands']}; "
                          "exports need a colour fit (fit without --bands)")
    kd = record["params"].get("kd", record["params"].get("ks", [0.0]))
    count = len(kd) if isinstance(kd, list) else 1
    if count not in (1, 3):
        raise BrdfdbError(f"{name!r}: the {record['model']} fit has {count} channels; exports need RGB")
    return count


def source_lobe(m: Measurement, record: dict[str, Any], target: str, direct: bool,
                seed: int = 0) -> tuple[Lobe, list[str], dict[str, Any] | None]:
    """The lobe for ``target`` from a fit: mapped, by formula (``direct``) or refitted."""
    model, params = record["model"], record["params"]
    channels = fit_channels(record, m.name)
    allowed = TARGET_DISTRIBUTIONS[target]
    pbr = target in PBR_TARGETS
    mapped = lobe_from_params(model, params, channels)
    if mapped is not None and _expressible(mapped[0], target):
        return mapped[0], mapped[1], None
    if direct:
        lobe, approx = lobe_direct(model, params, channels)
        if not _expressible(lobe, target):
            need = "a GGX lobe with Schlick Fresnel" if pbr else "a GGX lobe"
            raise BrdfdbError(f"--direct: target {target} needs {need}; a formula is not a fit; export "
                              "without --direct (refits the lobe to the samples)")
        return lobe, approx, None
    dist = "ggx" if "beckmann" not in allowed else _source_distribution(model)
    return _refit(m, record, dist, seed, "schlick" if pbr else None)


def _expressible(lobe: Lobe, target: str) -> bool:
    """Whether a target takes the lobe as it is (distribution, and Schlick for metallic-roughness)."""
    if lobe.form == "diffuse":
        return True
    if lobe.distribution not in TARGET_DISTRIBUTIONS[target]:
        return False
    return target not in PBR_TARGETS or lobe.fresnel == "schlick"


def _source_distribution(model: str) -> str:
    return "ggx" if ":ggx" in model else "beckmann"


#: Refits done in this process, by (source sha256, grid, samples, model, options): a scene or a
#: run of several targets refits a material once.
_REFITS: dict[tuple, dict[str, Any]] = {}


def _refit(m: Measurement, record: dict[str, Any], dist: str, seed: int,
           fres: str | None = None) -> tuple[Lobe, list[str], dict[str, Any]]:
    """A walter2007 lobe of ``dist`` (and Fresnel ``fres``) refitted to the stored samples."""
    from brdfdb.fit import FitOptions, fit

    model = record["model"]
    fres = fres or (model.rpartition("_")[2] if model.startswith("walter2007:") else (
        "schlick" if model.endswith("schlick") else "conductor"))
    key = f"walter2007:{dist}_{fres}"
    opts = FitOptions(metric=DEFAULT_METRIC, uncertainty=False, seed=seed,
                      max_theta_deg=float(record.get("max_theta_deg") or 80.0))
    cache_key = (m.source.sha256, m.grid, m.n_samples, key, opts)
    if cache_key not in _REFITS:
        _REFITS[cache_key] = fit(m, resolve_model(key), opts).to_record().to_json()
    rec = _REFITS[cache_key]
    lobe, approx = lobe_from_params(key, rec["params"], len(rec["channels"]))  # type: ignore[misc]
    approx.insert(0, f"{key} lobe refitted to the stored samples through the fitter (seed {seed}) in place "
                     f"of the {model} fit, which this target cannot express")
    return lobe, approx, {k: rec[k] for k in ("model", "metric", "error", "errors", "params", "warnings")}


def schlick_as_conductor(lobe: Lobe) -> tuple[Lobe, str]:
    """Conductor eta + i k with the same F0 as a Schlick (or F = 1) lobe, for renderers without Schlick.

    Dielectric-like F0 (at most DIELECTRIC_F0_MAX): eta = (1 + sqrt F0)/(1 - sqrt F0), k = 0;
    otherwise eta = 1, k = 2 sqrt(F0 / (1 - F0)) (pbrt-v4's ``ConductorMaterial`` reflectance form).
    """
    f0 = np.clip(np.asarray(lobe.f0 if lobe.fresnel == "schlick" else [1.0] * lobe.channels), 0.0, 0.9999)
    if float(f0.mean()) <= DIELECTRIC_F0_MAX:
        eta, k = (1.0 + np.sqrt(f0)) / (1.0 - np.sqrt(f0)), np.zeros_like(f0)
    else:
        eta, k = np.ones_like(f0), 2.0 * np.sqrt(f0 / (1.0 - f0))
    out = replace(lobe, fresnel="conductor", eta=_tup(eta), k=_tup(k), f0=())
    return out, ("Schlick Fresnel of F0 written as the conductor Fresnel of eta + i k with the same F0 "
                 "(equal at normal incidence, close elsewhere)")


def build(m: Measurement, records: list[FitRecord], target: str, model: str | None = None,
          direct: bool = False, seed: int = 0, samples: Samples | None = None) -> ExportMaterial:
    """The ExportMaterial of measurement ``m`` for ``target`` from its stored fits."""
    if target not in TARGET_DISTRIBUTIONS:
        raise BrdfdbError(f"unknown export target {target!r}; known: {', '.join(TARGET_DISTRIBUTIONS)}")
    record = choose_fit(records, m.name, model)
    lobe, approx, refit = source_lobe(m, record, target, direct, seed)
    return finish(m, record, target, lobe, approx, refit, samples, fit_own=not direct)


def finish(m: Measurement, record: dict[str, Any], target: str, lobe: Lobe, approx: list[str],
           refit: dict[str, Any] | None, samples: Samples | None = None,
           fit_own: bool = True) -> ExportMaterial:
    """Realise a lobe for a target, fit the target's own parameters where the mapping is not
    exact (``fit_own``; :mod:`brdfdb.export.refine`), decide its kind, and measure its error with
    the target's own BRDF."""
    from brdfdb.export import target_module

    module = target_module(target)
    realised, more, _ = module.realise(lobe)
    samples = samples or Samples(m, max_theta_deg=record.get("max_theta_deg"))
    scored = [(samples.error_of(obj.eval), obj, notes) for obj, notes in module.own(realised)]
    error, obj, own_notes = min(scored, key=lambda t: t[0])
    mapping = [*more, *own_notes]  # how the lobe was mapped onto the target's parameters
    approximations = [*approx, *mapping]
    if fit_own and module.space is not None and approximations:
        obj, error, note = _fit_own(module, target, [o for _, o, _ in scored], lobe, samples, obj, error)
        if note:  # the fitted parameters replace the mapped ones: the mapping's notes no longer apply
            approximations = [*approx, note]
    kind, decision = module.kind(obj) if hasattr(module, "kind") else decide_kind(obj)
    mat = ExportMaterial(
        name=m.name, target=target, lobe=obj if isinstance(obj, Lobe) else realised, kind=kind,
        decision=decision, source_model=record["model"], fit=_fit_summary(record), provenance=provenance(m),
        approximations=approximations, refit=refit, notes=[module.form_note(obj)], data_rms=samples.rms,
        own=obj, reference=module.REFERENCE)
    if isinstance(obj, PbrParams):
        mat.pbr = obj
    mat.notes.append(f"error evaluated with {module.REFERENCE}")
    mat.error = error
    mat.source_error = samples.source_error(record["model"], record["params"]) \
        if record["model"] != "simplified" else mat.error
    return mat


def _fit_own(module: Any, target: str, starts: list[Any], source: Lobe, samples: Samples,
             obj: Any, error: float) -> tuple[Any, float, str]:
    """The target's parameters fitted to the samples from every start (and, for a lobe, from the
    conductor nearest the source lobe); kept only if better than the mapping."""
    from brdfdb.export.refine import conductor_like, fit_space, subsample

    d = samples.data
    rows = subsample(d.wi.shape[0])
    sub = samples.subset(rows)
    best, best_e = obj, error
    extra: list[Any] = []
    if isinstance(obj, Lobe) and source.form != "diffuse" and source.fresnel != "conductor":
        like = conductor_like(replace(source, masking=obj.masking), d.wi[rows], d.wo[rows], d.w[rows],
                              d.cos_i[rows])
        extra = [module.space(replace(obj, ks=like.ks, fresnel="conductor", eta=like.eta, k=like.k, f0=()))]
    for start in starts:
        space = module.space(start)
        more = [sp.x0 for sp in extra if sp.x0.size == space.x0.size]
        cand, _ = fit_space(space, sub.error_of_obj, sub.residuals_of, more)
        e = samples.error_of(cand.eval)
        if e < best_e:
            best, best_e = cand, e
    if best is obj:
        return obj, error, ""
    return best, best_e, (f"{target} parameters fitted to the measurement through {module.REFERENCE}: "
                          f"error {error:.4g} as mapped from the lobe, {best_e:.4g} fitted")


def gate_problem(mat: ExportMaterial) -> str | None:
    """Why an exported material is not trustworthy, in words, or None (the export gate)."""
    e, src, rms = mat.error, mat.source_error, mat.data_rms
    if not np.isfinite(e) or e >= rms:
        fit = "the fit itself is no better" if src >= rms else f"the source fit's error is {src:.4g}"
        return f"error {e:.4g} is no better than black (the data's RMS is {rms:.4g}; {fit})"
    if e > GATE_FACTOR * src and e - src > GATE_FLOOR * rms:
        ratio = f"{e / src:.3g} times" if src > 0 else "far above"
        return (f"error {e:.4g} is {ratio} the source fit's {src:.4g} (the gate allows {GATE_FACTOR:g} "
                f"times, or {GATE_FLOOR:.0%} of the data's RMS {rms:.4g} more)")
    return None


def _fit_summary(record: dict[str, Any]) -> dict[str, Any]:
    keys = ("id", "model", "metric", "error", "errors", "params", "estimates", "channels", "warnings",
            "max_theta_deg", "n_samples", "optimizer", "seed", "mcmc")
    return {k: record[k] for k in keys if k in record}


def provenance(m: Measurement) -> dict[str, Any]:
    return {"name": m.name, "file_name": m.source.file_name, "format": m.source.format,
            "sha256": m.source.sha256, "description": m.description, "grid": m.grid,
            "channels": m.channels.describe(), "sample_name": m.metadata.get("SAMPLE_NAME", "")}


def diffuse_fit(samples: Samples) -> dict[str, Any]:
    """A Lambertian record solved in closed form under the (quadratic) default metric.

    For E = sqrt(sum w v (kd/pi - y)^2 cos^2 / sum w v): kd = pi sum w v cos^2 y / sum w v cos^2,
    clipped to [0, 1].
    """
    d = samples.data
    c2 = d.w_valid * d.cos_i[:, None] ** 2
    kd = np.pi * np.sum(c2 * d.y, axis=0) / np.maximum(np.sum(c2, axis=0), 1e-300)
    kd = np.clip(kd, 0.0, 1.0)
    return {"model": "lambert1760:default", "metric": DEFAULT_METRIC,
            "params": {"kd": [float(v) for v in kd]},
            "max_theta_deg": d.max_theta_deg, "note": "solved in closed form by the exporter"}


def write_text(path: Path, text: str) -> Path:
    """Write an output file whole, never through a link (:func:`brdfdb.safeio.write_file`)."""
    from brdfdb.safeio import write_file

    return write_file(path, text)


def note_written_name(mat: ExportMaterial, written: str, target: str, rule: str) -> None:
    """State in the material's notes (so in the file and on screen) that ``target`` could not
    hold its name as it is, and what was written instead (once, however often it is written)."""
    if written == mat.name:
        return
    note = f"the name {mat.name!r} is written as {written!r}: {rule}"
    if note not in mat.notes:
        mat.notes.append(note)


def comment_safe(text: str) -> str:
    """Text that is safe inside an XML/USD/pbrt comment (no '--', no line breaks, printable)."""
    clean = "".join(ch if ch.isprintable() else " " for ch in text)
    while "--" in clean:
        clean = clean.replace("--", "- -")
    return clean


# ---------------------------------------------------------------------------------------------
# A lobe's parameters as a search space (Mitsuba and pbrt-v4 fit their own parameters)

#: Bounds of the searched conductor index and extinction (the walter2007 model's bounds).
ETA_BOUNDS = (0.01, 10.0)
K_MAX = 20.0


def as_conductor(lobe: Lobe) -> Lobe:
    """The same lobe with a conductor Fresnel: a dielectric's ior as eta with k = 0, F = 1 as the
    near-perfect reflector eta = 1, k = K_MAX (F0 = 0.99), Schlick through its F0."""
    if lobe.fresnel == "conductor" or lobe.form == "diffuse":
        return lobe
    n = lobe.channels
    if lobe.fresnel == "dielectric":
        return replace(lobe, fresnel="conductor", eta=(lobe.ior,) * n, k=(0.0,) * n)
    if lobe.fresnel == "none":
        return replace(lobe, fresnel="conductor", eta=(1.0,) * n, k=(K_MAX,) * n)
    return schlick_as_conductor(lobe)[0]


def lobe_space(lobe: Lobe, grey_ks: bool) -> Any:
    """The lobe's own parameters: kd (or, with ``grey_ks``, the diffuse reflectance of a mix and
    its grey amount), ks, log alpha, log eta, k; a diffuse lobe varies kd only."""
    from brdfdb.export.refine import Space

    lobe = as_conductor(lobe)
    c = lobe.channels
    kd, ks = np.asarray(lobe.kd), np.asarray(lobe.ks)
    if lobe.form == "diffuse":
        return Space(kd.copy(), np.zeros(c), np.ones(c), lambda x: replace(lobe, kd=_tup(x)))
    if grey_ks:
        a = float(min(ks.mean(), 1.0))
        head = np.r_[np.clip(kd / max(1.0 - a, 1e-12), 0, 1), a]
        head_lo, head_hi = np.zeros(c + 1), np.ones(c + 1)
    else:
        head, head_lo, head_hi = np.r_[kd, ks], np.zeros(2 * c), np.ones(2 * c)
    nh = head.size
    x0 = np.r_[head, np.log(max(lobe.alpha, ALPHA_MIN)), np.log(np.clip(lobe.eta, *ETA_BOUNDS)),
               np.clip(lobe.k, 0.0, K_MAX)]
    lo = np.r_[head_lo, np.log(ALPHA_MIN), np.full(c, np.log(ETA_BOUNDS[0])), np.zeros(c)]
    hi = np.r_[head_hi, 0.0, np.full(c, np.log(ETA_BOUNDS[1])), np.full(c, K_MAX)]

    def make(x: FloatArray) -> Lobe:
        if grey_ks:
            a = float(x[c])
            kd_, ks_ = (1.0 - a) * x[:c], np.full(c, a)
        else:
            kd_, ks_ = x[:c], x[c:2 * c]
        return replace(lobe, kd=_tup(kd_), ks=_tup(ks_), alpha=float(np.exp(x[nh])),
                       eta=_tup(np.exp(x[nh + 1:nh + 1 + c])), k=_tup(x[nh + 1 + c:]))

    return Space(x0, lo, hi, make)
