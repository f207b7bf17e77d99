"""USD export: a ``UsdPreviewSurface`` material, written with usd-core (pxr).

UsdPreviewSurface specification (OpenUSD, "UsdPreviewSurface Specification") as its reference
implementation evaluates it (OpenUSD ``usdImaging/plugin/usdShaders/shaders/previewSurface.glslfx``,
``evaluateLight``), specular workflow (``useSpecularWorkflow`` 1):

    f = diffuseColor / pi (1 - F) + F D G / (4 cos theta_i cos theta_o),
    F = specularColor + (1 - specularColor)(1 - wo.H)^5   (F0 = specularColor, F90 = 1),
    D = GGX of alpha = roughness^2,  G = G1(wi) G1(wo), G1(w) = cos / (cos (1 - k) + k), k = alpha / 2

(the Schlick-Smith masking, not the exact Smith form). There is no specular weight: F rises to
1 at grazing whatever specularColor is, so a glTF ``specularFactor`` has no counterpart and the
parameters are fitted to the measurement through this BRDF (the stated error is its own). The
specular workflow is always written: it holds every metallic-workflow material (a metal's F0 as
specularColor, diffuseColor 0) and also a coloured F0 over a diffuse base. The prim's
``customData`` ``brdfdb`` holds provenance, approximations and errors; the layer's comment the
summary.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike
from pxr import Gf, Sdf, Tf, Usd, UsdShade

from brdfdb.errors import BrdfdbError
from brdfdb.export.files import comment_safe, note_written_name
from brdfdb.export.gltf import ROUGHNESS_MIN, extras
from brdfdb.export.gltf import realise as _gltf_realise
from brdfdb.export.gltf_brdf import PbrParams, pbr_from_lobe
from brdfdb.export.lobe import Lobe
from brdfdb.export.material import ExportMaterial
from brdfdb.export.refine import Space
from brdfdb.export.targets import Target
from brdfdb.geometry import above_horizon
from brdfdb.models.distributions import ALPHA_MIN
from brdfdb.models.fresnel import fresnel_schlick, normal_incidence
from brdfdb.safemath import COS_EPSILON, FloatArray

realise = _gltf_realise
#: Where the materials live in the stage.
SCOPE = "/Materials"
#: What the stated error evaluates.
REFERENCE = "the UsdPreviewSurface BRDF (specular workflow, previewSurface.glslfx evaluateLight)"


@dataclass(frozen=True)
class PreviewSurface:
    """UsdPreviewSurface inputs of the specular workflow (module notes)."""

    diffuse_color: tuple[float, float, float]
    specular_color: tuple[float, float, float]
    roughness: float

    def eval(self, wi: ArrayLike, wo: ArrayLike) -> FloatArray:
        """f (N, 3) in sr^-1, 0 below the horizon (module notes for the formula)."""
        wi = np.asarray(wi, dtype=np.float64).reshape(-1, 3)
        wo = np.asarray(wo, dtype=np.float64).reshape(-1, 3)
        alpha = max(self.roughness**2, ALPHA_MIN)
        ci, co = np.maximum(wi[:, 2], COS_EPSILON), np.maximum(wo[:, 2], COS_EPSILON)
        h = wi + wo
        hn = h / np.maximum(np.linalg.norm(h, axis=1, keepdims=True), 1e-300)
        ch = np.clip(hn[:, 2], 0.0, 1.0)
        d = alpha**2 / (np.pi * ((ch * ch) * (alpha**2 - 1.0) + 1.0) ** 2)  # GGX, Walter 2007 eq. 33
        k = 0.5 * alpha
        g = ci / (ci * (1.0 - k) + k) * co / (co * (1.0 - k) + k)
        c = np.clip(np.einsum("ij,ij->i", wo, hn), 0.0, 1.0)
        f = fresnel_schlick(c[:, None], np.asarray(self.specular_color))
        spec = f * (d * g / (4.0 * ci * co))[:, None]
        out = np.asarray(self.diffuse_color) / np.pi * (1.0 - f) + spec
        return np.where(above_horizon(wi, wo)[:, None], out, 0.0)


def from_pbr(p: PbrParams) -> PreviewSurface:
    """The specular-workflow reading of glTF parameters: F0 as specularColor, the diffuse base."""
    f0 = np.minimum(normal_incidence(p.ior) * np.asarray(p.specular_color), 1.0) * p.specular
    if p.metallic == 1.0:
        f0, base = np.asarray(p.base_color), np.zeros(3)
    else:
        base = np.asarray(p.base_color)
    return PreviewSurface(_rgb3(base), _rgb3(f0), float(p.roughness))


def _rgb3(x: ArrayLike) -> tuple[float, float, float]:
    v = np.asarray(x, dtype=np.float64).reshape(-1)
    return (float(v[0]), float(v[1]), float(v[2]))


def own(lobe: Lobe) -> list[tuple[PreviewSurface, list[str]]]:
    starts = [pbr_from_lobe(lobe, "dielectric")]
    if lobe.form != "diffuse":
        starts.append(pbr_from_lobe(lobe, "conductor"))
    return [(from_pbr(p), []) for p, _ in starts]


def space(s: PreviewSurface) -> Space:
    """diffuseColor, specularColor and roughness, all in [0, 1] (roughness from ROUGHNESS_MIN)."""
    def make(x: np.ndarray) -> PreviewSurface:
        return replace(s, diffuse_color=_rgb3(x[:3]), specular_color=_rgb3(x[3:6]), roughness=float(x[6]))

    x0 = np.r_[s.diffuse_color, s.specular_color, s.roughness]
    return Space(x0, np.r_[np.zeros(6), ROUGHNESS_MIN], np.ones(7), make)


def kind(s: PreviewSurface) -> tuple[str, str]:
    f0 = float(np.mean(s.specular_color))
    if f0 > 0.15 and max(s.diffuse_color) <= 0.15:
        return "conductor", f"specularColor mean {f0:.3g} > 0.15 with little diffuse"
    return "dielectric", f"specularColor mean {f0:.3g} over diffuseColor {max(s.diffuse_color):.3g} (max)"


def form_note(s: PreviewSurface) -> str:
    return ("written as UsdPreviewSurface, specular workflow (useSpecularWorkflow 1); F rises to 1 at "
            "grazing whatever specularColor is (no specular weight in UsdPreviewSurface)")


def define(stage: Usd.Stage, mat: ExportMaterial, name: str | None = None) -> UsdShade.Material:
    """Define the material (and its PreviewSurface shader) under /Materials."""
    p = mat.own
    assert isinstance(p, PreviewSurface)
    ident = Tf.MakeValidIdentifier(name or mat.name)
    material = UsdShade.Material.Define(stage, f"{SCOPE}/{ident}")
    shader = UsdShade.Shader.Define(stage, f"{SCOPE}/{ident}/PreviewSurface")
    shader.CreateIdAttr("UsdPreviewSurface")
    color, f3 = Sdf.ValueTypeNames.Color3f, Sdf.ValueTypeNames.Float
    shader.CreateInput("diffuseColor", color).Set(Gf.Vec3f(*p.diffuse_color))
    shader.CreateInput("roughness", f3).Set(float(p.roughness))
    shader.CreateInput("useSpecularWorkflow", Sdf.ValueTypeNames.Int).Set(1)
    shader.CreateInput("specularColor", color).Set(Gf.Vec3f(*p.specular_color))
    material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    material.GetPrim().SetCustomDataByKey("brdfdb", json.dumps(extras(mat), default=str))
    return material


def layer_comment(mat: ExportMaterial) -> str:
    """The summary as one printable line: USD's writer escapes most control characters in a
    comment, but a NUL ends it (the rest of the summary was lost)."""
    return " | ".join(comment_safe(line) for line in mat.summary_lines())


def write(mat: ExportMaterial, path: Path) -> list[Path]:
    """A ``.usda`` (text) or ``.usdc``/``.usd`` layer with the one material."""
    from brdfdb.safeio import staged_file

    # a prim name is an identifier (letters, digits, '_'); the full name is string metadata
    # (customData, the layer comment), which USD's writer quotes and escapes itself
    note_written_name(mat, Tf.MakeValidIdentifier(mat.name), "usd",
                      "USD prim names hold only letters, digits and '_' (the full name is in the "
                      "material's customData 'brdfdb')")
    layer = Sdf.Layer.CreateAnonymous(path.suffix or ".usda")
    stage = Usd.Stage.Open(layer)
    stage.GetRootLayer().comment = layer_comment(mat)
    define(stage, mat)
    with staged_file(path) as tmp:  # USD writes by file name: a fresh file, renamed into place
        if not stage.GetRootLayer().Export(str(tmp)):
            raise BrdfdbError(f"{path}: USD could not write the file")
    return [path]


TARGET = Target(
    name="usd", title="USD", suffixes=(".usda", ".usdc", ".usd"), distributions=("ggx",), pbr=True,
    reference=REFERENCE, realise=realise, own=own, form_note=form_note, write=write, space=space, kind=kind)
