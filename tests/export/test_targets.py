"""pbrt-v4, glTF, MaterialX, USD and JSON exports, each read back by its own library or parser."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from brdfdb.errors import BrdfdbError
from brdfdb.export import export_material
from brdfdb.export.pbrt import parse_named_materials


def test_pbrt_conductor_mix(store, tmp_path: Path) -> None:
    mat, (path,) = export_material(store, "vch_golden_yellow_rgb", "pbrt", tmp_path / "v.pbrt",
                                   model="walter2007:ggx_conductor")
    mats = parse_named_materials(path.read_text())
    stem = "vch_golden_yellow_rgb"
    assert set(mats) == {stem, f"{stem}.diffuse", f"{stem}.specular"}
    spec = mats["vch_golden_yellow_rgb.specular"]
    assert spec["type"] == "conductor" and spec["remaproughness"] == [False]
    assert spec["roughness"] == [pytest.approx(mat.lobe.alpha)]  # alpha written as roughness
    assert spec["eta"] == pytest.approx(list(mat.lobe.eta)) and spec["k"] == pytest.approx(list(mat.lobe.k))
    mix = mats["vch_golden_yellow_rgb"]
    assert mix["type"] == "mix" and mix["amount"] == [pytest.approx(mat.lobe.ks[0])]
    refl = np.asarray(mats["vch_golden_yellow_rgb.diffuse"]["reflectance"])
    np.testing.assert_allclose(refl * (1 - mix["amount"][0]), mat.lobe.kd, rtol=1e-12)
    assert mat.refit is None  # a GGX fit goes as it is
    assert "# error under l2" in path.read_text()


def test_pbrt_diffuse(store, tmp_path: Path) -> None:
    _, (path,) = export_material(store, "paper_white_rgb", "pbrt", tmp_path / "p.pbrt", model="lambert1760")
    mats = parse_named_materials(path.read_text())
    assert mats == {"paper_white_rgb": {"type": "diffuse", "reflectance": pytest.approx([0.8, 0.8, 0.78])}}


def test_gltf_read_back(store, tmp_path: Path) -> None:
    pygltflib = pytest.importorskip("pygltflib")
    mat, (path,) = export_material(store, "garnet_red", "gltf", tmp_path / "g.gltf")
    doc = pygltflib.GLTF2().load(str(path))
    (m,) = doc.materials
    assert m.pbrMetallicRoughness.roughnessFactor ** 2 == pytest.approx(mat.lobe.alpha)
    assert m.pbrMetallicRoughness.metallicFactor == 0.0 and mat.kind == "dielectric"
    assert m.pbrMetallicRoughness.baseColorFactor[:3] == pytest.approx(list(mat.pbr.base_color))
    for ext in m.extensions:
        assert ext in doc.extensionsUsed
    if "KHR_materials_ior" in m.extensions:
        assert m.extensions["KHR_materials_ior"]["ior"] == pytest.approx(mat.pbr.ior)
    info = m.extras["brdfdb"]
    assert info["error"] == pytest.approx(mat.error) and info["source"]["file_name"] == "garnet_red.astm"
    assert mat.lobe.fresnel == "schlick"  # refitted to glTF's own Fresnel


def test_gltf_metal_glb(store, tmp_path: Path) -> None:
    pygltflib = pytest.importorskip("pygltflib")
    mat, (path,) = export_material(store, "vch_golden_yellow_rgb", "gltf", tmp_path / "v.glb",
                                   model="walter2007:ggx_schlick")
    (m,) = pygltflib.GLTF2().load(str(path)).materials
    assert mat.kind == "conductor" and mat.refit is None
    assert m.pbrMetallicRoughness.metallicFactor == 1.0
    assert m.pbrMetallicRoughness.baseColorFactor[:3] == pytest.approx([0.9, 0.6, 0.1])


def test_materialx_validates(store, tmp_path: Path) -> None:
    mx = pytest.importorskip("MaterialX")
    mat, (path,) = export_material(store, "garnet_red", "materialx", tmp_path / "g.mtlx")
    doc = mx.createDocument()
    mx.readFromXmlFile(doc, str(path))
    lib = mx.createDocument()
    mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), lib)
    doc.importLibrary(lib)
    ok, message = doc.validate()
    assert ok, message
    names = {m.getName() for m in doc.getMaterialNodes()}
    assert names == {"garnet_red_standard_surface", "garnet_red_open_pbr"}
    ss = doc.getNode("garnet_red_standard_surface_shader")
    op = doc.getNode("garnet_red_open_pbr_shader")
    assert ss.getNodeDef().getName() == "ND_standard_surface_surfaceshader"
    assert op.getNodeDef().getName() == "ND_open_pbr_surface_surfaceshader"
    assert ss.getInputValue("specular_roughness") ** 2 == pytest.approx(mat.lobe.alpha, rel=1e-5)
    assert op.getInputValue("specular_ior") == pytest.approx(mat.pbr.ior, rel=1e-5)
    assert "error under l2" in path.read_text()


def test_usd_read_back(store, tmp_path: Path) -> None:
    pytest.importorskip("pxr")
    from pxr import Usd, UsdShade

    mat, (path,) = export_material(store, "vch_golden_yellow_rgb", "usd", tmp_path / "v.usda",
                                   model="walter2007:ggx_schlick")
    stage = Usd.Stage.Open(str(path))
    material = UsdShade.Material(stage.GetPrimAtPath("/Materials/vch_golden_yellow_rgb"))
    shader = UsdShade.Shader(stage.GetPrimAtPath("/Materials/vch_golden_yellow_rgb/PreviewSurface"))
    assert shader.GetIdAttr().Get() == "UsdPreviewSurface"
    source = material.GetSurfaceOutput().GetConnectedSource()
    assert source[0].GetPrim() == shader.GetPrim()
    assert shader.GetInput("roughness").Get() ** 2 == pytest.approx(mat.lobe.alpha, rel=1e-5)
    base = shader.GetInput("diffuseColor").Get()
    assert list(base) == pytest.approx(list(mat.pbr.base_color), rel=1e-6)
    info = json.loads(material.GetPrim().GetCustomDataByKey("brdfdb"))
    assert info["error"] == pytest.approx(mat.error)
    assert "error under l2" in stage.GetRootLayer().comment


def test_json_everything(store, tmp_path: Path) -> None:
    _, (path,) = export_material(store, "cayman", "json", tmp_path / "c.json")
    data = json.loads(path.read_text())
    assert data["schema"] == "brdfdb-export/1" and data["units"]["alpha"].startswith("1")
    assert data["lobe"]["model"] == "walter2007:beckmann_dielectric" and data["kind"] == "dielectric"
    assert data["error"] == pytest.approx(data["source_error"])
    assert data["provenance"]["sha256"] and data["fit"]["model"] == "walter2007:beckmann_dielectric"
    assert "decision" in data and data["metric"] == "l2"


def test_missing_folder_is_one_line(store, tmp_path: Path) -> None:
    with pytest.raises(BrdfdbError, match="does not exist"):
        export_material(store, "cayman", "json", tmp_path / "nope" / "c.json")
