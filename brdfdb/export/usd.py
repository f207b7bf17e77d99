"""USD export: a ``UsdPreviewSurface`` material, written with usd-core (pxr).

UsdPreviewSurface specification (OpenUSD, "UsdPreviewSurface Specification"): ``roughness``
is squared to the GGX alpha, so roughness = sqrt(alpha); metallic workflow (``metallic``,
``diffuseColor`` as the metal's F0, ``ior``) or, when the fit needs a coloured or weighted
specular, specular workflow (``useSpecularWorkflow`` 1, ``specularColor`` the colour at normal
incidence, edge white). The parameters come from the glTF-style metallic-roughness set, so the
stated error is that of the glTF 2.0 reference BRDF, which UsdPreviewSurface approximates.
The prim's ``customData`` ``brdfdb`` holds provenance, approximations and errors; the layer's
comment holds the summary.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Tf, Usd, UsdShade

from brdfdb.errors import BrdfdbError
from brdfdb.export.gltf import extras
from brdfdb.export.gltf import realise as _gltf_realise
from brdfdb.export.material import ExportMaterial
from brdfdb.models.fresnel import normal_incidence

realise = _gltf_realise
#: Where the materials live in the stage.
SCOPE = "/Materials"


def _specular_workflow(mat: ExportMaterial) -> bool:
    p = mat.pbr
    assert p is not None
    coloured = max(abs(c - 1.0) for c in p.specular_color) > 1e-6
    return p.metallic == 0.0 and (abs(p.specular - 1.0) > 1e-6 or coloured)


def define(stage: Usd.Stage, mat: ExportMaterial, name: str | None = None) -> UsdShade.Material:
    """Define the material (and its PreviewSurface shader) under /Materials."""
    p = mat.pbr
    assert p is not None
    ident = Tf.MakeValidIdentifier(name or mat.name)
    material = UsdShade.Material.Define(stage, f"{SCOPE}/{ident}")
    shader = UsdShade.Shader.Define(stage, f"{SCOPE}/{ident}/PreviewSurface")
    shader.CreateIdAttr("UsdPreviewSurface")
    color, f3 = Sdf.ValueTypeNames.Color3f, Sdf.ValueTypeNames.Float
    shader.CreateInput("diffuseColor", color).Set(Gf.Vec3f(*p.base_color))
    shader.CreateInput("roughness", f3).Set(float(p.roughness))
    shader.CreateInput("ior", f3).Set(float(p.ior))
    if _specular_workflow(mat):
        f0 = p.specular * np.minimum(normal_incidence(p.ior) * np.asarray(p.specular_color), 1.0)
        shader.CreateInput("useSpecularWorkflow", Sdf.ValueTypeNames.Int).Set(1)
        shader.CreateInput("specularColor", color).Set(Gf.Vec3f(*(float(v) for v in f0)))
    else:
        shader.CreateInput("useSpecularWorkflow", Sdf.ValueTypeNames.Int).Set(0)
        shader.CreateInput("metallic", f3).Set(float(p.metallic))
    material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    material.GetPrim().SetCustomDataByKey("brdfdb", json.dumps(extras(mat), default=str))
    return material


def write(mat: ExportMaterial, path: Path) -> list[Path]:
    """A ``.usda`` (text) or ``.usdc``/``.usd`` layer with the one material."""
    if not path.parent.is_dir():
        raise BrdfdbError(f"{path}: folder {path.parent} does not exist")
    layer = Sdf.Layer.CreateAnonymous(path.suffix or ".usda")
    stage = Usd.Stage.Open(layer)
    stage.GetRootLayer().comment = " | ".join(mat.summary_lines())
    define(stage, mat)
    if not stage.GetRootLayer().Export(str(path)):
        raise BrdfdbError(f"{path}: USD could not write the file")
    return [path]
