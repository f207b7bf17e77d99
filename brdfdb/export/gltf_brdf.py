"""glTF 2.0 metallic-roughness: the parameter set of the glTF, MaterialX and USD targets, and its
reference BRDF (glTF 2.0 specification, Appendix B, with KHR_materials_ior/specular).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from brdfdb.export.lobe import Lobe, as_tuple
from brdfdb.geometry import above_horizon
from brdfdb.models.distributions import ALPHA_MIN
from brdfdb.models.fresnel import fresnel_schlick, ior_from_f0, normal_incidence
from brdfdb.safemath import FloatArray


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
        ok = above_horizon(wi, wo)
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
    kd, ks = np.asarray(as_tuple(lobe.kd, 3)[:3]), np.asarray(as_tuple(lobe.ks, 3)[:3])
    f0 = np.asarray(as_tuple(lobe.f0, 3)[:3]) if lobe.fresnel == "schlick" else lobe.normal_reflectance()[:3]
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
    ior = float(ior_from_f0(f0max)) if f0max > 0 else 1.0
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
    v = as_tuple(a, 3)
    return (v[0], v[1], v[2])
