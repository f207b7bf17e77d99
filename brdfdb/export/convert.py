"""From a stored fit's parameters to a renderer-neutral lobe, reading the model's facts.

* Fits of the renderers' own form (separable Smith Beckmann or GGX, Walter 2007
  normalisation: ``walter2007``; anisotropic: ``heitz2014``) and Lambertian fits map one to one; the exact erf
  Smith-Beckmann masking loses only its masking form (up to 0.6 % in G1 G1, stated).
* Any other model is refitted (:mod:`brdfdb.export.session`); with ``direct`` the map is by
  formula instead: a cosine power of N.H (Blinn-Phong) n -> Beckmann alpha = sqrt(2 / (n + 2))
  (Walter 2007, Sec. 5.2), of R.V (Phong) read as N.H to the power 4n; Cook-Torrance published
  ks -> 4 ks (the pi-denominator form is four times the Walter form), V-groove G -> Smith,
  Gaussian D -> Beckmann of the same m.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from brdfdb.errors import BrdfdbError
from brdfdb.export.facts import RENDERER_G1, fact, is_diffuse_only, is_renderer_lobe, model_of
from brdfdb.export.kind import DIELECTRIC_F0_MAX
from brdfdb.export.lobe import Lobe, as_tuple
from brdfdb.models.fresnel import ior_from_f0
from brdfdb.models.tangent import canonical_rotation


def lobe_from_params(model: str, params: dict[str, Any], channels: int) -> tuple[Lobe, list[str]] | None:
    """The lobe of a fit whose model maps one to one (renderer form, Lambertian), else None."""
    cls = model_of(model)
    kd = as_tuple(params.get("kd", 0.0), channels)
    if is_diffuse_only(cls):
        return Lobe(kd=kd, ks=(0.0,) * channels), []
    if not is_renderer_lobe(cls):
        return None
    dist, fres = fact(cls, "distribution"), fact(cls, "fresnel")
    approx = []
    if fact(cls, "g1") != RENDERER_G1[dist]:
        approx.append("exact erf Smith-Beckmann masking written as the rational Smith G1 renderers use "
                      "(up to 0.6 % in G1 G1)")
    lobe = Lobe(kd=kd, ks=as_tuple(params["ks"], channels), distribution=dist, fresnel=fres,
                **_shape(params))
    return _with_fresnel(lobe, params, channels), approx


def _shape(params: dict[str, Any]) -> dict[str, Any]:
    """The lobe's roughness fields: m (isotropic), or alpha_u, alpha_v and the rotation in [0, pi/2)
    (the same BRDF, :func:`brdfdb.models.tangent.canonical_rotation`)."""
    if "m" in params:
        return {"alpha": float(params["m"])}
    au, av, r = canonical_rotation(*(float(params[k]) for k in ("alpha_u", "alpha_v", "rotation")))
    return {"alpha": au, "alpha_v": av, "rotation": r}


def _with_fresnel(lobe: Lobe, params: dict[str, Any], channels: int) -> Lobe:
    """The lobe with its Fresnel parameters from a fit's (eta and kappa, eta, or F0)."""
    if lobe.fresnel == "conductor":
        return replace(lobe, eta=as_tuple(params["eta"], channels), k=as_tuple(params["kappa"], channels))
    if lobe.fresnel == "dielectric":
        return replace(lobe, ior=float(params["eta"]))
    return replace(lobe, f0=as_tuple(params["F0"], channels))


def lobe_direct(model: str, params: dict[str, Any], channels: int) -> tuple[Lobe, list[str]]:
    """A lobe by formula from models that do not map one to one (asked for with ``direct``)."""
    mapped = lobe_from_params(model, params, channels)
    if mapped is not None:
        return mapped
    cls = model_of(model)
    if fact(cls, "specular_lobe") in ("half_cosine", "mirror_cosine"):
        return _from_cosine_power(cls, params, channels)
    if fact(cls, "masking") == "v_groove":
        return _from_cook_torrance(cls, params, channels)
    raise BrdfdbError(f"no direct map from model {model!r} to a renderer lobe; export without --direct "
                      "(refits a walter2007 lobe)")


def _from_cosine_power(cls: Any, params: dict[str, Any], channels: int) -> tuple[Lobe, list[str]]:
    """Blinn-Phong (or Phong read as Blinn-Phong) as a Beckmann lobe with F = 1."""
    kd, ks = as_tuple(params.get("kd", 0.0), channels), np.asarray(as_tuple(params.get("ks", 0.0), channels))
    n = float(params["n"])
    approx = []
    if fact(cls, "specular_lobe") == "mirror_cosine":
        n, approx = 4.0 * n, ["Phong (R.V)^n read as Blinn-Phong (N.H)^(4n) (same highlight width)"]
    alpha = float(np.sqrt(2.0 / (n + 2.0)))
    # D_Beckmann(alpha) ~ (n + 2)/(2 pi) (N.H)^n; matched at normal incidence, where 4 cos cos = 4
    scale = (n + 8.0) / (n + 2.0) if fact(cls, "normalized") else 8.0 * np.pi / (n + 2.0)
    approx += [f"Blinn-Phong exponent n = {n:g} mapped to Beckmann alpha = sqrt(2/(n+2)) = {alpha:.4g} "
               "(Walter 2007, Sec. 5.2); ks matched at normal incidence; Fresnel taken as 1"]
    return Lobe(kd=kd, ks=as_tuple(ks * scale), alpha=alpha, distribution="beckmann", fresnel="none"), approx


def _from_cook_torrance(cls: Any, params: dict[str, Any], channels: int) -> tuple[Lobe, list[str]]:
    """Cook-Torrance as a Beckmann lobe with Smith masking, in the Walter normalisation."""
    kd, ks = as_tuple(params.get("kd", 0.0), channels), np.asarray(as_tuple(params.get("ks", 0.0), channels))
    published = bool(fact(cls, "published"))
    approx = ["V-groove masking replaced by Smith masking"]
    if fact(cls, "distribution") == "gaussian":
        approx.append("Gaussian D replaced by Beckmann D of the same m")
    fresnel = "schlick" if fact(cls, "fresnel") == "schlick" else "conductor"
    lobe = Lobe(kd=kd, ks=as_tuple(ks * (4.0 if published else 1.0)), alpha=float(params["m"]),
                distribution="beckmann", fresnel=fresnel)
    if published:
        approx.append("published ks (pi denominator) written as 4 ks (Walter 2007 normalisation)")
    return _with_fresnel(lobe, params, channels), approx


def schlick_as_conductor(lobe: Lobe) -> tuple[Lobe, str]:
    """Conductor eta + i k with the same F0 as a Schlick (or F = 1) lobe, for renderers without Schlick.

    Dielectric-like F0 (at most DIELECTRIC_F0_MAX): eta = (1 + sqrt F0)/(1 - sqrt F0), k = 0;
    otherwise eta = 1, k = 2 sqrt(F0 / (1 - F0)) (pbrt-v4's ``ConductorMaterial`` reflectance form).
    """
    f0 = np.clip(np.asarray(lobe.f0 if lobe.fresnel == "schlick" else [1.0] * lobe.channels), 0.0, 0.9999)
    if float(f0.mean()) <= DIELECTRIC_F0_MAX:
        eta, k = ior_from_f0(f0), np.zeros_like(f0)
    else:
        eta, k = np.ones_like(f0), 2.0 * np.sqrt(f0 / (1.0 - f0))
    out = replace(lobe, fresnel="conductor", eta=as_tuple(eta), k=as_tuple(k), f0=())
    return out, ("Schlick Fresnel of F0 written as the conductor Fresnel of eta + i k with the same F0 "
                 "(equal at normal incidence, close elsewhere)")
