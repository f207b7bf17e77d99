"""glTF 2.0 export: a metallic-roughness material, written with pygltflib.

glTF 2.0 specification, Sec. 3.9 and Appendix B (the BRDF): roughness is perceptual,
alpha_GGX = roughness^2, so roughness = sqrt(alpha); masking is separable Smith GGX and metals
use Schlick's Fresnel with F0 = baseColor. KHR_materials_ior (``ior``, default 1.5) and
KHR_materials_specular (``specularFactor``, ``specularColorFactor``: dielectric
f0 = min(((ior - 1)/(ior + 1))^2 specularColor, 1), weight specularFactor) are written when
they carry the fit (values other than their defaults, dielectrics only). glTF has only GGX,
so a Beckmann fit arrives as a refitted GGX lobe. An anisotropic lobe is written with
KHR_materials_anisotropy (``anisotropyStrength``, ``anisotropyRotation``; the mapping and its
source in :mod:`brdfdb.export.gltf_brdf`). The material's ``extras.brdfdb`` holds the
provenance, the approximations and the error of the glTF BRDF against the measurement.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pygltflib

from brdfdb.export.files import write_text
from brdfdb.export.gltf_brdf import PbrParams, pbr_from_lobe
from brdfdb.export.lobe import Lobe
from brdfdb.export.material import ExportMaterial
from brdfdb.export.refine import ROTATION_SPAN, Space
from brdfdb.export.scene import fill_gltf, gltf_references
from brdfdb.export.targets import SceneFill, Target

#: Values closer than this to an extension's default leave the extension out.
DEFAULT_TOL = 1e-6
GENERATOR = "brdfdb export"


#: What the stated error evaluates.
REFERENCE = "the glTF 2.0 reference BRDF (Appendix B, KHR_materials_ior/specular/anisotropy)"
#: Searched ranges: roughness 0.01 (alpha = 1e-4, the model floor) to 1; ior 1 to 3 (F0 up to 0.25).
ROUGHNESS_MIN = 0.01
IOR_BOUNDS = (1.0, 3.0)


def realise(lobe: Lobe) -> tuple[Lobe, list[str], list[str]]:
    return replace(lobe, masking="separable"), [], []


def own(lobe: Lobe) -> list[tuple[PbrParams, list[str]]]:
    """Both metallic-roughness readings of the lobe (metal and dielectric); the better one is kept."""
    if lobe.form == "diffuse":
        return [pbr_from_lobe(lobe, "dielectric")]
    return [pbr_from_lobe(lobe, "dielectric"), pbr_from_lobe(lobe, "conductor")]


def space(p: PbrParams) -> Space:
    """glTF's own parameters: base colour, roughness; a dielectric's ior, specular weight and colour
    too (a diffuse one, specular weight 0, only its base colour); and, for an anisotropic material,
    its anisotropy strength and rotation."""
    base = np.asarray(p.base_color)
    if p.specular <= 0.0 and p.metallic != 1.0:
        return Space(base.copy(), np.zeros(3), np.ones(3), lambda x: replace(p, base_color=_rgb3(x)))
    if p.metallic == 1.0:
        x0, lo, hi = np.r_[base, p.roughness], np.r_[np.zeros(3), ROUGHNESS_MIN], np.ones(4)
    else:
        x0 = np.r_[base, p.roughness, p.ior, p.specular, p.specular_color]
        lo = np.r_[np.zeros(3), ROUGHNESS_MIN, IOR_BOUNDS[0], 0.0, np.zeros(3)]
        hi = np.r_[np.ones(3), 1.0, IOR_BOUNDS[1], 1.0, np.ones(3)]
    n = x0.size
    if p.anisotropic:  # strength in [0, 1], the rotation a quarter turn either way
        r = p.anisotropy_rotation
        x0, lo, hi = np.r_[x0, p.anisotropy_strength, r], np.r_[lo, 0.0, r - ROTATION_SPAN], \
            np.r_[hi, 1.0, r + ROTATION_SPAN]

    def make(x: np.ndarray) -> PbrParams:
        q = replace(p, base_color=_rgb3(x[:3]), roughness=float(x[3]))
        if p.metallic != 1.0:
            q = replace(q, ior=float(x[4]), specular=float(x[5]), specular_color=_rgb3(x[6:9]))
        if p.anisotropic:
            q = replace(q, anisotropy_strength=float(x[n]), anisotropy_rotation=float(x[n + 1]))
        return q

    return Space(x0, lo, hi, make)


def _rgb3(x: np.ndarray) -> tuple[float, float, float]:
    return (float(x[0]), float(x[1]), float(x[2]))


def kind(p: PbrParams) -> tuple[str, str]:
    if p.metallic == 1.0:
        return "conductor", "glTF metallic 1 fits the measurement better than metallic 0"
    if p.specular <= 0.0:
        return "diffuse", "no specular lobe (specularFactor 0)"
    return "dielectric", "glTF metallic 0 fits the measurement at least as well as metallic 1"


def form_note(p: PbrParams) -> str:
    return "written as a glTF 2.0 metallic-roughness material"


def extras(mat: ExportMaterial) -> dict[str, Any]:
    """The provenance block every metallic-roughness target carries."""
    return {"material": mat.name, "source": mat.provenance, "model": mat.source_model,
            "fit_metric": mat.fit.get("metric"), "kind": mat.kind, "decision": mat.decision,
            "approximations": mat.approximations, "notes": mat.notes, "metric": mat.metric,
            "error": mat.error, "source_error": mat.source_error, "data_rms": mat.data_rms,
            "refit": None if mat.refit is None else {k: mat.refit[k] for k in ("model", "error")}}


def gltf_material(mat: ExportMaterial, name: str | None = None) -> tuple[pygltflib.Material, list[str]]:
    """The pygltflib Material and the extensions it uses."""
    p: PbrParams = mat.pbr  # type: ignore[assignment]
    exts: dict[str, Any] = {}
    if p.metallic == 0.0 and abs(p.ior - 1.5) > DEFAULT_TOL:
        exts["KHR_materials_ior"] = {"ior": p.ior}
    if p.metallic == 0.0 and (abs(p.specular - 1.0) > DEFAULT_TOL or
                              max(abs(c - 1.0) for c in p.specular_color) > DEFAULT_TOL):
        exts["KHR_materials_specular"] = {"specularFactor": p.specular,
                                          "specularColorFactor": list(p.specular_color)}
    if p.anisotropy_strength > DEFAULT_TOL:
        exts["KHR_materials_anisotropy"] = {"anisotropyStrength": p.anisotropy_strength,
                                            "anisotropyRotation": p.anisotropy_rotation}
    pbr = pygltflib.PbrMetallicRoughness(baseColorFactor=[*p.base_color, 1.0], metallicFactor=p.metallic,
                                         roughnessFactor=p.roughness)
    material = pygltflib.Material(name=name or mat.name, pbrMetallicRoughness=pbr, extensions=exts,
                                  extras={"brdfdb": extras(mat)})
    return material, sorted(exts)


def to_gltf(mat: ExportMaterial) -> pygltflib.GLTF2:
    material, used = gltf_material(mat)
    return pygltflib.GLTF2(asset=pygltflib.Asset(version="2.0", generator=GENERATOR), materials=[material],
                           extensionsUsed=used)


def write(mat: ExportMaterial, path: Path) -> list[Path]:
    """``.gltf`` (JSON) or ``.glb`` (binary)."""
    from brdfdb.safeio import write_file

    doc = to_gltf(mat)
    if path.suffix.lower() == ".glb":
        return [write_file(path, b"".join(doc.save_to_bytes()))]
    return [write_text(path, doc.gltf_to_json() + "\n")]


TARGET = Target(
    name="gltf", title="glTF", suffixes=(".gltf", ".glb"), distributions=("ggx",), pbr=True,
    reference=REFERENCE, realise=realise, own=own, form_note=form_note, write=write, space=space, kind=kind,
    scene=SceneFill((".gltf", ".glb"), gltf_references, fill_gltf), anisotropic=True)
