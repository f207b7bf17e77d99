"""glTF 2.0 metallic-roughness: the parameter set of the glTF, MaterialX and USD targets, and its
reference BRDF (glTF 2.0 specification, Appendix B, with KHR_materials_ior/specular/anisotropy).

KHR_materials_anisotropy (Khronos glTF repository, extensions/2.0/Khronos/KHR_materials_anisotropy,
"Anisotropy" and "Implementation"): the direction of increased roughness is the tangent turned by
``anisotropyRotation`` (radians, counter-clockwise from the tangent in tangent-bitangent space);
along it *directionAlphaRoughness* = mix(*materialAlphaRoughness*, 1, *strength*^2), across it the
material's alpha = roughness^2. Its specular term is ``BRDF_specularAnisotropicGGX``: F D V with
``D_GGX_anisotropic`` and the height-correlated ``V_GGX_anisotropic`` = clamp(0.5 / (N.L |(a_t T.V,
a_b B.V, N.V)| + N.V |(a_t T.L, a_b B.L, N.L)|), 0, 1), evaluated here as written there. From a
lobe (alpha_u, alpha_v, rotation r): alpha = min(alpha_u, alpha_v), strength =
sqrt((max - min) / (1 - min)), and anisotropyRotation = r when alpha_u is the larger, r + pi/2
otherwise (exact in both alphas).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from brdfdb.export.lobe import Lobe, as_tuple
from brdfdb.geometry import above_horizon
from brdfdb.models.distributions import ALPHA_MIN
from brdfdb.models.fresnel import fresnel_schlick, ior_from_f0, normal_incidence
from brdfdb.models.tangent import rotated_xy
from brdfdb.safemath import COS_EPSILON, FloatArray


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
    anisotropy_strength: float = 0.0  # KHR_materials_anisotropy anisotropyStrength
    anisotropy_rotation: float = 0.0  # anisotropyRotation, radians from the tangent

    @property
    def anisotropic(self) -> bool:
        return self.anisotropy_strength > 0.0

    def alphas(self) -> tuple[float, float]:
        """(alpha_t, alpha_b): along the anisotropy direction and across it (module notes)."""
        alpha = max(self.roughness**2, ALPHA_MIN)
        s2 = self.anisotropy_strength**2
        return alpha * (1.0 - s2) + s2, alpha

    def eval(self, wi: ArrayLike, wo: ArrayLike) -> FloatArray:
        """The glTF 2.0 BRDF (Appendix B with KHR_materials_ior/specular), (N, 3).

        f = mix(dielectric, metal, metallic); metal = specular_brdf * schlick(base_color);
        dielectric = fresnel_mix: (1 - w max(F)) base_color/pi + w F specular_brdf, with
        F = f0 + (1 - f0)(1 - |V.H|)^5, f0 = min(((ior-1)/(ior+1))^2 specular_color, 1),
        w = specular; specular_brdf = D_GGX G_Smith / (4 |N.L| |N.V|), alpha = roughness^2.
        """
        base = np.asarray(self.base_color)
        wi = np.asarray(wi, dtype=np.float64).reshape(-1, 3)
        wo = np.asarray(wo, dtype=np.float64).reshape(-1, 3)
        s = self._specular_brdf(wi, wo)  # D G / (4 cos cos), the same in every channel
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


    def _specular_brdf(self, wi: FloatArray, wo: FloatArray) -> FloatArray:
        """D V (N, 1): Appendix B's separable Smith GGX, or the anisotropy extension's own form."""
        if self.anisotropic:
            at, ab = self.alphas()
            return anisotropic_ggx(wi, wo, at, ab, self.anisotropy_rotation)[:, None]
        alpha = max(self.roughness**2, ALPHA_MIN)
        spec = Lobe(kd=(0.0,) * 3, ks=(1.0,) * 3, alpha=alpha, distribution="ggx", fresnel="none")
        return spec.eval(wi, wo)


def anisotropic_ggx(wi: FloatArray, wo: FloatArray, at: float, ab: float, rotation: float) -> FloatArray:
    """KHR_materials_anisotropy's D_GGX_anisotropic V_GGX_anisotropic (N,), L = wi, V = wo, the
    anisotropy direction T at ``rotation`` from +x, B = N x T; 0 below the horizon."""
    ok = above_horizon(wi, wo)
    h = wi + wo
    h = h / np.maximum(np.linalg.norm(h, axis=1, keepdims=True), 1e-300)
    tl, bl = rotated_xy(wi, rotation)
    tv, bv = rotated_xy(wo, rotation)
    th, bh = rotated_xy(h, rotation)
    nl, nv, nh = np.maximum(wi[:, 2], COS_EPSILON), np.maximum(wo[:, 2], COS_EPSILON), h[:, 2]
    a2 = at * ab
    w2 = a2 / ((ab * th) ** 2 + (at * bh) ** 2 + (a2 * nh) ** 2)
    d = a2 * w2 * w2 / np.pi
    ggxv = nl * np.sqrt((at * tv) ** 2 + (ab * bv) ** 2 + nv**2)
    ggxl = nv * np.sqrt((at * tl) ** 2 + (ab * bl) ** 2 + nl**2)
    v = np.clip(0.5 / (ggxv + ggxl), 0.0, 1.0)
    return np.where(ok, d * v, 0.0)


def anisotropy_of(lobe: Lobe) -> tuple[float, float, float]:
    """(roughness, anisotropyStrength, anisotropyRotation) of a lobe's alpha_u, alpha_v, rotation
    (module notes); an isotropic lobe has strength 0."""
    lobe = lobe.canonical()
    au, av = lobe.alphas
    low, high = min(au, av), max(au, av)
    rough = float(np.sqrt(max(low, 0.0)))
    if lobe.isotropic or high <= low:
        return rough, 0.0, 0.0
    strength = float(np.sqrt(np.clip((high - low) / max(1.0 - low, 1e-12), 0.0, 1.0)))
    rotation = lobe.rotation if au >= av else lobe.rotation + 0.5 * np.pi
    return rough, strength, float(rotation)


def pbr_from_lobe(lobe: Lobe, kind: str) -> tuple[PbrParams, list[str]]:
    """Metallic-roughness parameters of a Schlick GGX lobe, and what that approximates.

    Metal: base colour = ks F0 (exact for ks = 1). Dielectric: specular weight w = max ks,
    f0 = ks F0 / w through ior = (1 + sqrt f0max)/(1 - sqrt f0max) and specular colour
    f0 / f0max (exact for grey ks), base colour kd / (1 - w f0max) (glTF darkens the diffuse by
    1 - w max F; exact at normal incidence only).
    """
    notes = []
    rough, strength, rotation = anisotropy_of(lobe)
    aniso = {"anisotropy_strength": strength, "anisotropy_rotation": rotation}
    if strength > 0.0:
        notes.append(f"anisotropic: KHR_materials_anisotropy strength {strength:.6g}, rotation "
                     f"{rotation:.6g} rad from alpha_u, alpha_v (exact in both alphas); the extension's "
                     "height-correlated V replaces the fit's separable Smith masking")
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
        return PbrParams(_rgb(np.clip(ks * f0, 0.0, 1.0)), 1.0, rough, **aniso), notes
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
    return PbrParams(_rgb(base), 0.0, rough, ior, w, _rgb(spec_color), **aniso), notes


def _rgb(a: ArrayLike) -> tuple[float, float, float]:
    v = as_tuple(a, 3)
    return (v[0], v[1], v[2])
