"""Mitsuba 3 loads the exported XML, and its BSDF agrees with our evaluation of the material."""

from __future__ import annotations

from functools import partial
from pathlib import Path

import numpy as np
import pytest

from brdfdb.export import export_material as _export_material
from brdfdb.export.mitsuba import bsdf_dict

mi = pytest.importorskip("mitsuba")

#: The fixture's fits are hand-written, not all good ones; these tests are about what each target
#: writes and evaluates, so they write past the export gate (tests/export/test_gate.py tests it).
export_material = partial(_export_material, force=True)

#: (material, model or None) covering diffuse, Beckmann conductor blend, GGX dielectric blend,
#: Beckmann dielectric blend and a Blinn-Phong direct map (F = 1).
CASES = [("paper_white_rgb", "lambert1760"), ("vch_golden_yellow_rgb", "walter2007:beckmann_conductor"),
         ("garnet_red", None), ("cayman", None), ("acryl_blue", "direct")]


@pytest.fixture(scope="module", autouse=True)
def _variant() -> None:
    mi.set_variant("scalar_rgb")


def _pairs(n: int = 1000) -> tuple[np.ndarray, np.ndarray]:
    gen = np.random.default_rng(7)
    out = []
    for _ in range(2):
        ct, ph = gen.uniform(0.03, 1.0, n), gen.uniform(0, 2 * np.pi, n)
        st = np.sqrt(1 - ct**2)
        out.append(np.column_stack([st * np.cos(ph), st * np.sin(ph), ct]))
    return out[0], out[1]


def _mitsuba_eval(bsdf, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """f cos(theta_o) from Mitsuba (TOOLCHAIN.md), divided back to f."""
    ctx, out = mi.BSDFContext(), np.zeros((len(wi), 3))
    for j in range(len(wi)):
        si = mi.SurfaceInteraction3f()
        si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
        si.wi = mi.Vector3f(*wi[j])
        out[j] = np.array(bsdf.eval(ctx, si, mi.Vector3f(*wo[j])))
    return out / wo[:, 2:3]


@pytest.mark.parametrize(("name", "model"), CASES)
def test_load_file_and_eval_agree(store, tmp_path: Path, name: str, model: str | None) -> None:
    direct = model == "direct"
    mat, (path,) = export_material(store, name, "mitsuba", tmp_path / f"{name}.xml",
                                   model=None if direct else model, direct=direct)
    bsdf = mi.load_file(str(path))
    wi, wo = _pairs()
    ours = mat.lobe.eval(wi, wo)
    theirs = _mitsuba_eval(bsdf, wi, wo)
    rel = np.abs(theirs - ours) / np.maximum(np.abs(ours), 1e-6)
    assert rel.max() < 1e-3, f"{name}: max relative difference {rel.max():.3g}"
    assert mat.error == pytest.approx(mat.source_error, rel=1e-9) or mat.approximations


def test_form_and_comments_are_written(store, tmp_path: Path) -> None:
    _, (path,) = export_material(store, "vch_golden_yellow_rgb", "mitsuba", tmp_path / "v.xml",
                                   model="walter2007:beckmann_conductor")
    text = path.read_text()
    assert 'type="blendbsdf"' in text and text.count('type="roughconductor"') == 1
    assert "error under l2" in text and "source vch_golden_yellow_rgb.bsdf" in text
    assert '<string name="distribution" value="beckmann" />' in text


def test_python_dict_matches_xml(store, tmp_path: Path) -> None:
    mat, (path,) = export_material(store, "garnet_red", "mitsuba", tmp_path / "g.py")
    scope: dict = {}
    exec(path.read_text(), scope)  # the file is ours, a plain dict literal
    assert scope["BSDF"] == bsdf_dict(mat)
    wi, wo = _pairs(50)
    np.testing.assert_allclose(_mitsuba_eval(mi.load_dict(scope["BSDF"]), wi, wo), mat.lobe.eval(wi, wo),
                               rtol=1e-3)


def test_sphere_renders(store, tmp_path: Path) -> None:
    _, (path,) = export_material(store, "vch_golden_yellow_rgb", "mitsuba", tmp_path / "v.xml")
    scene = mi.load_dict({
        "type": "scene", "integrator": {"type": "path", "max_depth": 3},
        "sensor": {"type": "perspective", "fov": 30, "to_world": mi.ScalarTransform4f().look_at(
            origin=[0, 0, 5], target=[0, 0, 0], up=[0, 1, 0]),
            "film": {"type": "hdrfilm", "width": 32, "height": 32}, "sampler": {"type": "independent",
                                                                              "sample_count": 4}},
        "sphere": {"type": "sphere", "bsdf": mi.load_file(str(path))},
        "light": {"type": "constant"},
    })
    img = np.array(mi.render(scene))
    assert img.shape == (32, 32, 3) and np.all(np.isfinite(img)) and img.max() > 0


def test_blend_above_one_is_exact(tmp_path: Path) -> None:
    """max kd + max ks > 1: the scaled reflectances exceed 1 and go as unbounded srgb textures."""
    import xml.etree.ElementTree as ET

    from brdfdb.export import Lobe
    from brdfdb.export.mitsuba import dict_to_element

    lobe = Lobe(kd=(0.3, 0.2, 0.1), ks=(0.95, 0.9, 0.8), alpha=0.15, distribution="ggx",
                fresnel="conductor", eta=(1.5,) * 3, k=(0.0,) * 3)
    root = dict_to_element(bsdf_dict(lobe))
    root.set("version", "3.0.0")
    wi, wo = _pairs(200)
    for bsdf in (mi.load_dict(bsdf_dict(lobe)), mi.load_string(ET.tostring(root, encoding="unicode"))):
        np.testing.assert_allclose(_mitsuba_eval(bsdf, wi, wo), lobe.eval(wi, wo), rtol=1e-3, atol=1e-7)
