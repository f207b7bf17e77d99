"""Scenes get exactly the materials they reference, each as simple as the tolerance allows."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from brdfdb.errors import BrdfdbError
from brdfdb.export.scene import fill_scene, parse_tolerance
from brdfdb.store import Store

mi = pytest.importorskip("mitsuba")


@pytest.fixture(scope="module", autouse=True)
def _variant() -> None:
    mi.set_variant("scalar_rgb")

SCENE = """<scene version="3.0.0">
  <!-- two spheres, two database materials out of the store's seven -->
  <bsdf type="diffuse" id="brdfdb:paper_white_rgb"/>
  <integrator type="path"><integer name="max_depth" value="3"/></integrator>
  <sensor type="perspective">
    <float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="0, 0, 6" target="0, 0, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
    <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/></film>
  </sensor>
  <emitter type="constant"/>
  <shape type="sphere">
    <point name="center" value="-1.1, 0, 0"/>
    <ref id="brdfdb:paper_white_rgb"/>
  </shape>
  <shape type="sphere">
    <point name="center" value="1.1, 0, 0"/>
    <ref id="brdfdb:vch_golden_yellow_rgb"/>
  </shape>
</scene>
"""


@pytest.fixture
def scene(tmp_path: Path) -> Path:
    path = tmp_path / "in" / "scene.xml"
    path.parent.mkdir()
    path.write_text(SCENE)
    return path


def test_mitsuba_scene_two_of_seven(store, scene: Path, tmp_path: Path) -> None:
    assert len(store.names()) == 7
    before = scene.read_bytes()
    result = fill_scene(store, scene, tmp_path / "out", tolerance=0.05)
    assert scene.read_bytes() == before  # the input is never modified
    assert set(result.materials) == {"paper_white_rgb", "vch_golden_yellow_rgb"}
    assert result.materials["paper_white_rgb"].form == "diffuse"  # matte: a plain diffuse
    assert result.materials["vch_golden_yellow_rgb"].form != "diffuse"
    text = result.scene.read_text()
    top = [el for el in ET.fromstring(text) if el.tag == "bsdf"]
    assert len(top) == 2  # exactly the two referenced materials
    assert 'id="brdfdb:paper_white_rgb"' in text and 'id="brdfdb:vch_golden_yellow_rgb"' in text
    assert "cayman" not in text
    loaded = mi.load_file(str(result.scene))
    img = np.array(mi.render(loaded))
    assert img.shape == (32, 32, 3) and np.all(np.isfinite(img)) and img.max() > 0
    records = sorted(p.name for p in result.records)
    assert records == ["paper_white_rgb.json", "vch_golden_yellow_rgb.json"]
    rec = json.loads(result.records[0].read_text())
    assert rec["error"] is not None and rec["provenance"]["name"] in result.materials


def test_zero_tolerance_keeps_the_best(store, scene: Path, tmp_path: Path) -> None:
    """With no tolerance the candidate of lowest error is kept (the diffuse on a tie), and the
    scene holds that one: the two candidates are remade here and compared with what was written."""
    from brdfdb.export import build, get_target
    from brdfdb.export.assemble import finish
    from brdfdb.export.choose import diffuse_fit
    from brdfdb.export.convert import lobe_from_params
    from brdfdb.export.mitsuba import bsdf_dict
    from brdfdb.export.samples import Samples

    result = fill_scene(store, scene, tmp_path / "out", tolerance=0.0)
    written = {el.get("id"): el for el in ET.fromstring(result.scene.read_text()) if el.tag == "bsdf"}
    kept = {}
    for ref, mat in result.materials.items():
        m = store.load(ref)
        samples = Samples(m)
        rec = diffuse_fit(samples)
        lobe, _ = lobe_from_params(rec.model, rec.params, 3)
        diffuse = finish(m, rec, get_target("mitsuba"), lobe,
                         ["closed-form Lambertian (the simplest candidate)"], None, samples)
        fitted = build(m, store.fits(ref), "mitsuba", samples=samples)
        best = min((diffuse, fitted), key=lambda c: c.error)  # min keeps the first (the diffuse) on a tie
        kept[ref] = "diffuse" if best is diffuse else "fit"
        assert (mat.source_model, mat.form, mat.approximations) == \
            (best.source_model, best.form, best.approximations)
        assert mat.error == pytest.approx(best.error, rel=1e-12)
        assert mat.notes[-1] == (f"simplest of 2 candidates within tolerance 0 of the data RMS "
                                 f"(best error {best.error:.6g})")
        assert written[f"brdfdb:{ref}"].get("type") == bsdf_dict(best)["type"]
    assert kept["vch_golden_yellow_rgb"] == "fit"  # the metal's fit is far better than any diffuse
    assert result.choices["vch_golden_yellow_rgb"].startswith("the walter2007:")


def test_unknown_reference_lists_closest(store, scene: Path, tmp_path: Path) -> None:
    scene.write_text(SCENE.replace("brdfdb:vch_golden_yellow_rgb", "brdfdb:vch_golden_yelow"))
    with pytest.raises(BrdfdbError, match=r"brdfdb:vch_golden_yelow is not in the store; closest: vch_gol"):
        fill_scene(store, scene, tmp_path / "out")
    assert not (tmp_path / "out" / "scene.xml").exists()


def test_reference_by_sha256(store, scene: Path, tmp_path: Path) -> None:
    sha = store.summary("paper_white_rgb").sha256[:12]
    scene.write_text(SCENE.replace("brdfdb:paper_white_rgb", f"brdfdb:{sha}"))
    result = fill_scene(store, scene, tmp_path / "out")
    assert result.materials[sha].name == "paper_white_rgb"


def test_hostile_name_stays_inside(store_path: Path, tmp_path: Path) -> None:
    path = tmp_path / "hostile.sqlite"
    with Store(store_path, read_only=True) as src, Store(path) as dst:
        m = src.load("colodur_napoli_4f_rgb")
        dst.ingest(replace(m, name="../../x"))
    scene = tmp_path / "s.xml"
    scene.write_text('<scene version="3.0.0"><shape type="sphere"><ref id="brdfdb:../../x"/></shape></scene>')
    out = tmp_path / "deep" / "out"
    with Store(path, read_only=True) as store:
        result = fill_scene(store, scene, out)
    for p in [result.scene, *result.records]:
        assert out.resolve() in p.resolve().parents
    assert not (tmp_path / "x.json").exists() and not (tmp_path / "deep" / "x.json").exists()


def test_gltf_scene(store, tmp_path: Path) -> None:
    pygltflib = pytest.importorskip("pygltflib")
    doc = pygltflib.GLTF2(asset=pygltflib.Asset(version="2.0"), materials=[
        pygltflib.Material(name="brdfdb:garnet_red"), pygltflib.Material(name="plain"),
        pygltflib.Material(name="other", extras={"brdfdb": "paper_white_rgb"})])
    src = tmp_path / "s.gltf"
    src.write_text(doc.gltf_to_json())
    result = fill_scene(store, src, tmp_path / "out")
    back = pygltflib.GLTF2().load(str(result.scene))
    assert [m.name for m in back.materials] == ["brdfdb:garnet_red", "plain", "other"]
    assert back.materials[1].extras in ({}, None)  # untouched
    assert back.materials[0].extras["brdfdb"]["material"] == "garnet_red"
    assert back.materials[2].pbrMetallicRoughness.metallicFactor == 0.0
    assert set(result.materials) == {"garnet_red", "paper_white_rgb"}


def test_tolerance_parsing() -> None:
    assert parse_tolerance("5%") == pytest.approx(0.05) and parse_tolerance("0.1") == 0.1
    with pytest.raises(BrdfdbError, match="tolerance"):
        parse_tolerance("five")


def test_comment_blocks_precede_their_own_bsdf(store, tmp_path: Path) -> None:
    """Two materials referenced only by <ref>: each inserted definition follows its own comment
    block (before: the second block was inserted inside the first)."""
    scene = tmp_path / "refs.xml"
    scene.write_text('<scene version="3.0.0"><shape type="sphere"><ref id="brdfdb:paper_white_rgb"/></shape>'
                     '<shape type="sphere"><ref id="brdfdb:colodur_napoli_4f_rgb"/></shape></scene>')
    result = fill_scene(store, scene, tmp_path / "out")
    parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
    root = ET.fromstring(result.scene.read_text(), parser=parser)
    owner = None
    for el in root:
        if el.tag is ET.Comment and "brdfdb export of material" in el.text:
            owner = el.text.split("'")[1]
        elif el.tag is ET.Comment:
            assert owner is not None
        elif el.tag == "bsdf":
            assert el.get("id") == f"brdfdb:{owner}"
            owner = None


def test_swap_is_reported(tmp_path: Path) -> None:
    """A glTF scene whose tolerance lets a plain diffuse in place of a fit that is better than it by
    more than the tolerance: refused with the reason (before: swapped silently); --force writes it
    and says so."""
    pygltflib = pytest.importorskip("pygltflib")
    from brdfdb.export import build, get_target
    from brdfdb.export.assemble import finish
    from brdfdb.export.choose import diffuse_fit
    from brdfdb.export.convert import lobe_from_params
    from brdfdb.export.samples import Samples as _Samples
    from tests.export.conftest import record
    from tests.export.test_gate import GRAZING, MODEL, grazing_measurement

    path = tmp_path / "s.sqlite"
    with Store(path) as st:
        st.ingest(grazing_measurement())
        st.save_fit("grazing_paint", record(MODEL, GRAZING, 0.0), {"trace": np.zeros((1, 3))})
    with Store(path, read_only=True) as st:
        m = st.load("grazing_paint")
        samples = _Samples(m)
        fitted = build(m, st.fits("grazing_paint"), "gltf", samples=samples)
        rec = diffuse_fit(samples)
        lobe, _ = lobe_from_params(rec.model, rec.params, 3)
        diffuse = finish(m, rec, get_target("gltf"), lobe, [], None, samples)
        # a tolerance that admits the diffuse against the export, not against the fit itself
        lo = (diffuse.error - fitted.error) / samples.rms
        hi = (diffuse.error - fitted.source_error) / samples.rms
        assert lo < hi
        tol = 0.5 * (lo + hi)
        doc = pygltflib.GLTF2(asset=pygltflib.Asset(version="2.0"),
                              materials=[pygltflib.Material(name="brdfdb:grazing_paint")])
        src = tmp_path / "s.gltf"
        src.write_text(doc.gltf_to_json())
        with pytest.raises(BrdfdbError, match=r"plain diffuse .* in place of the walter2007:beckmann_sch"):
            fill_scene(st, src, tmp_path / "out", tolerance=tol)
        assert not (tmp_path / "out" / "s.gltf").exists()
        result = fill_scene(st, src, tmp_path / "out", tolerance=tol, force=True)
    assert result.problems and result.materials["grazing_paint"].form == "diffuse"
    assert any("WARNING" in n for n in result.materials["grazing_paint"].notes)
