"""pbrt-v4, glTF, MaterialX, USD and JSON exports, each read back by its own library or parser."""

from __future__ import annotations

import json
from functools import partial
from pathlib import Path

import numpy as np
import pytest

from brdfdb.errors import BrdfdbError
from brdfdb.export import Lobe, Samples
from brdfdb.export import export_material as _export_material
from tests.export.pbrt_reader import parse_named_materials

#: The fixture's fits are hand-written, not all good ones; these tests are about what each target
#: writes and evaluates, so they write past the export gate (tests/export/test_gate.py tests it).
export_material = partial(_export_material, force=True)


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
    assert m.pbrMetallicRoughness.roughnessFactor == pytest.approx(mat.pbr.roughness)
    assert m.pbrMetallicRoughness.metallicFactor == mat.pbr.metallic
    assert (mat.kind == "conductor") == (mat.pbr.metallic == 1.0)
    assert m.pbrMetallicRoughness.baseColorFactor[:3] == pytest.approx(list(mat.pbr.base_color))
    for ext in m.extensions:
        assert ext in doc.extensionsUsed
    if "KHR_materials_ior" in m.extensions:
        assert m.extensions["KHR_materials_ior"]["ior"] == pytest.approx(mat.pbr.ior)
    info = m.extras["brdfdb"]
    assert info["error"] == pytest.approx(mat.error) and info["source"]["file_name"] == "garnet_red.astm"
    assert mat.lobe.fresnel == "schlick"  # refitted to glTF's own Fresnel


def test_gltf_metal_glb(store, tmp_path: Path) -> None:
    """A metal's mapping (base colour = ks F0), and a .glb that holds what the material says."""
    pygltflib = pytest.importorskip("pygltflib")
    from brdfdb.export.gltf_brdf import Lobe, pbr_from_lobe

    metal = Lobe(kd=(0.0,) * 3, ks=(1.0,) * 3, alpha=0.01, fresnel="schlick", f0=(0.9, 0.6, 0.1))
    p, _ = pbr_from_lobe(metal, "conductor")
    assert p.metallic == 1.0 and p.base_color == pytest.approx((0.9, 0.6, 0.1))
    mat, (path,) = export_material(store, "vch_golden_yellow_rgb", "gltf", tmp_path / "v.glb",
                                   model="walter2007:ggx_schlick")
    (m,) = pygltflib.GLTF2().load(str(path)).materials
    assert mat.refit is None
    assert m.pbrMetallicRoughness.metallicFactor == mat.pbr.metallic
    assert m.pbrMetallicRoughness.baseColorFactor[:3] == pytest.approx(list(mat.pbr.base_color))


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
    assert ss.getInputValue("specular_roughness") == pytest.approx(mat.pbr.roughness, rel=1e-5)
    assert op.getInputValue("specular_ior") == pytest.approx(mat.pbr.ior, rel=1e-5)
    assert "error under l2" in path.read_text()
    from brdfdb.export import PbrParams

    back = PbrParams(tuple(ss.getInputValue("base_color").asTuple()), ss.getInputValue("metalness"),
                     ss.getInputValue("specular_roughness"), ss.getInputValue("specular_IOR"),
                     ss.getInputValue("specular"), tuple(ss.getInputValue("specular_color").asTuple()))
    stated = json.loads(doc.getMaterialNodes()[0].getAttribute("brdfdb"))["error"]
    assert Samples(store.load("garnet_red")).error_of(back.eval) == pytest.approx(stated, rel=1e-5)


def test_usd_read_back(store, tmp_path: Path) -> None:
    """pxr reads the file back; the PreviewSurface of the values read gives the stated error."""
    pytest.importorskip("pxr")
    from pxr import Usd, UsdShade

    from brdfdb.export.usd import PreviewSurface

    mat, (path,) = export_material(store, "vch_golden_yellow_rgb", "usd", tmp_path / "v.usda",
                                   model="walter2007:ggx_schlick")
    stage = Usd.Stage.Open(str(path))
    material = UsdShade.Material(stage.GetPrimAtPath("/Materials/vch_golden_yellow_rgb"))
    shader = UsdShade.Shader(stage.GetPrimAtPath("/Materials/vch_golden_yellow_rgb/PreviewSurface"))
    assert shader.GetIdAttr().Get() == "UsdPreviewSurface"
    source = material.GetSurfaceOutput().GetConnectedSource()
    assert source[0].GetPrim() == shader.GetPrim()
    assert shader.GetInput("useSpecularWorkflow").Get() == 1
    back = PreviewSurface(tuple(shader.GetInput("diffuseColor").Get()),
                          tuple(shader.GetInput("specularColor").Get()), shader.GetInput("roughness").Get())
    info = json.loads(material.GetPrim().GetCustomDataByKey("brdfdb"))
    samples = Samples(store.load("vch_golden_yellow_rgb"))
    assert samples.error_of(back.eval) == pytest.approx(info["error"], rel=1e-5)  # float32 in the file
    assert info["error"] == pytest.approx(mat.error) and "UsdPreviewSurface" in " ".join(info["notes"])
    assert "glTF" not in " ".join(info["notes"])
    assert "error under l2" in stage.GetRootLayer().comment


def test_usd_grazing_term_is_its_own() -> None:
    """UsdPreviewSurface: F = specularColor + (1 - specularColor)(1 - c)^5, no weight; with
    specularColor 0 and no diffuse, f at normal incidence is 0 and at grazing F D G/(4 cos cos)."""
    from brdfdb.export.usd import PreviewSurface

    s = PreviewSurface((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.3)
    up = np.array([[0.0, 0.0, 1.0]])
    assert s.eval(up, up) == pytest.approx(np.zeros((1, 3)), abs=1e-12)
    t = np.radians(70.0)
    wi, wo = np.array([[np.sin(t), 0, np.cos(t)]]), np.array([[-np.sin(t), 0, np.cos(t)]])
    alpha, c = 0.09, np.cos(t)  # H = +z, wo.H = cos 70
    d = 1.0 / (np.pi * alpha**2)  # GGX at theta_h = 0 (Walter 2007 eq. 33)
    g1 = c / (c * (1 - alpha / 2) + alpha / 2)
    np.testing.assert_allclose(s.eval(wi, wo), (1 - c) ** 5 * d * g1 * g1 / (4 * c * c), rtol=1e-12)


def test_targets_carry_their_own_notes(store, tmp_path: Path) -> None:
    """glTF, MaterialX and USD notes each describe their own target and evaluation."""
    notes = {}
    for target in ("gltf", "materialx", "usd"):
        mat, _ = export_material(store, "garnet_red", target, tmp_path / f"g.{target}")
        notes[target] = " ".join(mat.notes)
    assert "glTF 2.0 metallic-roughness material" in notes["gltf"]
    assert "MaterialX" in notes["materialx"] and "not evaluated" in notes["materialx"]
    assert "UsdPreviewSurface" in notes["usd"] and "glTF" not in notes["usd"]


def test_gltf_stated_error_from_the_file(store, tmp_path: Path) -> None:
    """pygltflib reads the file; the glTF BRDF of the values read gives the stated error."""
    pygltflib = pytest.importorskip("pygltflib")
    from brdfdb.export import PbrParams

    _, (path,) = export_material(store, "garnet_red", "gltf", tmp_path / "g.gltf")
    (m,) = pygltflib.GLTF2().load(str(path)).materials
    pbr, ext = m.pbrMetallicRoughness, m.extensions
    spec = ext.get("KHR_materials_specular", {})
    back = PbrParams(tuple(pbr.baseColorFactor[:3]), pbr.metallicFactor, pbr.roughnessFactor,
                     ext.get("KHR_materials_ior", {}).get("ior", 1.5), spec.get("specularFactor", 1.0),
                     tuple(spec.get("specularColorFactor", (1.0, 1.0, 1.0))))
    samples = Samples(store.load("garnet_red"))
    assert samples.error_of(back.eval) == pytest.approx(m.extras["brdfdb"]["error"], rel=1e-9)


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


def test_json_notes_do_not_contradict(store, tmp_path: Path) -> None:
    """A refitted lobe is not called exact (before: 'refitted ... in place of the fit' next to
    'renderer-neutral lobe (exact)')."""
    _, (path,) = export_material(store, "acryl_blue", "json", tmp_path / "a.json")
    data = json.loads(path.read_text())
    assert any("refitted" in a for a in data["approximations"])
    assert not any("(exact)" in n for n in data["notes"])
    fields = {k: tuple(v) if isinstance(v, list) else v for k, v in data["lobe"].items()
              if k not in ("form", "model", "model_params")}
    samples = Samples(store.load("acryl_blue"))
    assert data["error"] == pytest.approx(samples.error_of(Lobe(**fields).eval), rel=1e-9)
