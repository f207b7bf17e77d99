"""Anisotropic fits exported to every target, checked against each target's own evaluation.

Data: Mitsuba 3 ``roughconductor`` (variant scalar_rgb) with ``alpha_u`` != ``alpha_v``, GGX and
Beckmann, its tangent turned by a known rotation (``tests.mitsuba_eval.mitsuba_f``: Mitsuba's
tangent is its local +x, so a turned sample is Mitsuba evaluated on directions turned back), on a
goniometer-like set as in tests/fit/test_anisotropic_recovery.py. The stored fit is the truth as
a ``heitz2014`` record (an anisotropic fit that found it), so the exporter's mapping is tested,
not the fitter.

References, test by test: Mitsuba 3 itself loading the written XML (the standalone BSDF, and the
sample scene's turned rectangle intersected by rays, so the tangent frame is Mitsuba's own, from
``dp_du``); the ``heitz2014`` model (Heitz 2014 / Walter 2007) the data came from; the
KHR_materials_anisotropy text (alpha_t = mix(alpha, 1, strength^2), alpha_b = alpha = roughness^2,
rotation counter-clockwise from the tangent); pbrt-v4's conductor parameters (``uroughness``,
``vroughness``, ``remaproughness``) read by the project's pbrt parser; OpenPBR 1.0's and Standard
Surface's roughness-anisotropy formulas as MaterialX's own libraries define them
(``NG_open_pbr_anisotropy``, ``mx_roughness_anisotropy``), read back with MaterialX.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from brdfdb.cli.main import main
from brdfdb.export import ExportGateError, Samples, export_material
from brdfdb.export.gltf_brdf import PbrParams, anisotropic_ggx, pbr_from_lobe
from brdfdb.export.lobe import Lobe
from brdfdb.geometry import directions_to_angles
from brdfdb.measurement import Channels, Measurement, SourceInfo
from brdfdb.models import get_model
from brdfdb.store import Store
from tests.directions import goniometer_pairs, random_directions
from tests.export.conftest import record
from tests.mitsuba_eval import mitsuba_f

mi = pytest.importorskip("mitsuba")

#: Gold-like RGB index (Johnson & Christy 1972 at about 650, 550, 450 nm).
ETA, KAPPA = [0.166, 0.43, 1.38], [3.15, 2.455, 1.85]
#: (name, distribution, alpha_u, alpha_v, rotation): a clear anisotropy each way; the Beckmann one
#: with alpha_u < alpha_v and a rotation past a quarter turn (written swapped).
CASES = [("brushed_ggx", "ggx", 0.08, 0.3, np.radians(30.0)),
         ("brushed_beckmann", "beckmann", 0.25, 0.1, np.radians(112.0))]
#: Mitsuba evaluates in float32: relative agreement seen about 3e-6; the bound leaves room.
FLOAT32_RTOL = 2e-5


@pytest.fixture(scope="module", autouse=True)
def _variant() -> None:
    mi.set_variant("scalar_rgb")


def truth(dist: str, au: float, av: float, rotation: float) -> tuple[str, dict]:
    """The heitz2014 record of the lobe that made the data."""
    return f"heitz2014:{dist}_conductor", {"kd": [0.0] * 3, "ks": [1.0] * 3, "alpha_u": au, "alpha_v": av,
                                           "rotation": rotation, "eta": ETA, "kappa": KAPPA}


def measurement(name: str, dist: str, au: float, av: float, rotation: float) -> Measurement:
    bsdf = mi.load_dict({"type": "roughconductor", "distribution": dist, "alpha_u": au, "alpha_v": av,
                         "eta": {"type": "rgb", "value": ETA}, "k": {"type": "rgb", "value": KAPPA}})
    wi, wo = goniometer_pairs()
    f = mitsuba_f(bsdf, wi, wo, rotation)
    return Measurement(name=name, angles=directions_to_angles(wi, wo), values=f,
                       valid=np.ones(f.shape, dtype=bool), channels=Channels.rgb(),
                       source=SourceInfo(file_name=f"{name} (mitsuba roughconductor)", format="synthetic"),
                       grid="scattered", weights=None)


@pytest.fixture(scope="module")
def aniso_store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("aniso") / "brdfdb.sqlite"
    with Store(path) as store:
        for name, dist, au, av, rot in CASES:
            store.ingest(measurement(name, dist, au, av, rot))
            model, params = truth(dist, au, av, rot)
            store.save_fit(name, record(model, params, 0.0), {"trace": np.zeros((1, 3))})
    return path


def _export(store_path: Path, name: str, target: str, out: Path, **kw):
    with Store(store_path, read_only=True) as store:
        mat, paths = export_material(store, name, target, out, **kw)
        samples = Samples(store.load(name))
    return mat, paths, samples


def _scene_f(scene: object, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """f (N, 3) of the scene's sample shape, through rays that hit it at its centre: the shading
    frame (and so the anisotropy's tangent) is the one Mitsuba builds from the shape's dp_du."""
    ctx, out = mi.BSDFContext(), np.empty((len(wi), 3))
    for j in range(len(wi)):
        si = scene.ray_intersect(mi.Ray3f(mi.Point3f(*(0.5 * wi[j])), mi.Vector3f(*(-wi[j]))))
        assert si.is_valid()
        value = si.bsdf().eval(ctx, si, si.to_local(mi.Vector3f(*wo[j])))
        out[j] = [value[0], value[1], value[2]]
    return out / wo[:, 2:3]


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_mitsuba_export_is_the_fit(aniso_store: Path, tmp_path: Path, case: tuple) -> None:
    """The written roughconductor, on the written sample shape, is the heitz2014 fit at random
    direction pairs (Mitsuba 3 evaluating), and the error stated is Mitsuba's own at the samples."""
    name, dist, au, av, rot = case
    mat, paths, samples = _export(aniso_store, name, "mitsuba", tmp_path / f"{name}.xml")
    assert [p.name for p in paths] == [f"{name}.xml", f"{name}_sample.xml"]
    text = paths[0].read_text()
    assert 'name="alpha_u"' in text and 'name="alpha_v"' in text and 'name="alpha"' not in text
    wi, wo = random_directions(400, np.random.default_rng(3))
    model, params = truth(dist, au, av, rot)
    expected = get_model(model).eval(params, wi, wo)
    got = _scene_f(mi.load_file(str(paths[1])), wi, wo)
    assert np.max(np.abs(got - expected) / np.maximum(expected, 1e-3)) < FLOAT32_RTOL
    # the standalone BSDF is the lobe in Mitsuba's tangent frame: turned by the written rotation
    bsdf = mi.load_file(str(paths[0]))
    turned = mitsuba_f(bsdf, wi, wo, mat.lobe.rotation)
    assert np.max(np.abs(turned - expected) / np.maximum(expected, 1e-3)) < FLOAT32_RTOL
    d = samples.data
    stated = samples.error(mitsuba_f(bsdf, d.wi, d.wo, mat.lobe.rotation))
    assert mat.error == pytest.approx(stated, abs=1e-5 * mat.data_rms)
    assert f"exported {mat.error:.6g}" in text
    assert mat.approximations == []  # the exact mapping: nothing refitted


def test_the_rotation_is_needed(aniso_store: Path, tmp_path: Path) -> None:
    """The same BSDF on an unturned tangent is far from the fit: the turn carries information."""
    name, dist, au, av, rot = CASES[0]
    _, paths, _ = _export(aniso_store, name, "mitsuba", tmp_path / "b.xml")
    wi, wo = random_directions(200, np.random.default_rng(4))
    model, params = truth(dist, au, av, rot)
    expected = get_model(model).eval(params, wi, wo)
    unturned = mitsuba_f(mi.load_file(str(paths[0])), wi, wo)
    assert np.max(np.abs(unturned - expected) / np.maximum(expected, 1e-3)) > 0.1


def test_a_quarter_turn_is_a_swap(tmp_path: Path) -> None:
    """(alpha_u, alpha_v, r + pi/2) is (alpha_v, alpha_u, r): written swapped, with no sample shape,
    and Mitsuba's BSDF on the plain tangent is the heitz2014 lobe (the Python dict form too)."""
    from brdfdb.export import mitsuba as target
    from brdfdb.export.material import ExportMaterial

    lobe = Lobe(kd=(0.0,) * 3, ks=(1.0,) * 3, alpha=0.05, alpha_v=0.2, rotation=0.5 * np.pi,
                distribution="ggx", fresnel="conductor", eta=tuple(ETA), k=tuple(KAPPA))
    realised, _, _ = target.realise(lobe)
    assert realised.alphas == (0.2, 0.05) and realised.rotation == 0.0
    mat = ExportMaterial(name="q", target="mitsuba", lobe=realised, kind="conductor", decision="",
                         source_model="heitz2014:ggx_conductor", fit={}, provenance={})
    paths = target.write(mat, tmp_path / "q.xml")
    assert [p.name for p in paths] == ["q.xml"]
    wi, wo = random_directions(200, np.random.default_rng(5))
    expected = lobe.eval(wi, wo)
    got = mitsuba_f(mi.load_file(str(paths[0])), wi, wo)
    assert np.max(np.abs(got - expected) / np.maximum(expected, 1e-3)) < FLOAT32_RTOL
    namespace: dict = {}
    exec(target.to_python(mat), namespace)  # our own writer's output
    assert "sample_scene" not in namespace and namespace["BSDF"]["alpha_u"] == 0.2


def test_pbrt_export_writes_both_roughnesses_and_the_turn(aniso_store: Path, tmp_path: Path) -> None:
    """uroughness/vroughness with remaproughness false, the turn of the tangent stated with a sample
    quad, and the stated error that of the written values (height-correlated anisotropic Smith)."""
    from tests.export.pbrt_reader import parse_named_materials

    name = CASES[0][0]
    mat, (path,), samples = _export(aniso_store, name, "pbrt", tmp_path / "a.pbrt")
    text = path.read_text()
    (spec,) = [p for p in parse_named_materials(text).values() if p["type"] == "conductor"]
    assert spec["remaproughness"] == [False] and "roughness" not in spec
    lobe = mat.lobe.canonical()
    assert (spec["uroughness"][0], spec["vroughness"][0]) == lobe.alphas
    assert lobe.alphas[0] != pytest.approx(lobe.alphas[1], rel=0.2)  # still clearly anisotropic
    deg = float(np.degrees(lobe.rotation))
    assert f"#     Rotate {deg!r} 0 0 1" in text and "tangent rotation" in text
    assert samples.error_of(mat.lobe.eval) == pytest.approx(mat.error, rel=1e-12)
    assert mat.lobe.masking == "height_correlated"


def test_gltf_mapping_is_the_extension_s() -> None:
    """The KHR_materials_anisotropy mapping of a lobe, checked by the extension's own formula, and
    its specular term (D_GGX_anisotropic V_GGX_anisotropic) against the heitz2014 GGX D with
    height-correlated Smith masking where V is not clamped."""
    lobe = Lobe(kd=(0.0,) * 3, ks=(1.0,) * 3, alpha=0.3, alpha_v=0.08, rotation=0.4, distribution="ggx",
                fresnel="schlick", f0=(0.9, 0.8, 0.5))
    p, _ = pbr_from_lobe(lobe, "conductor")
    alpha = p.roughness**2
    s2 = p.anisotropy_strength**2
    assert alpha == pytest.approx(0.08, rel=1e-12)  # alpha_b = the material's roughness squared
    assert alpha * (1 - s2) + s2 == pytest.approx(0.3, rel=1e-12)  # alpha_t = mix(alpha, 1, s^2)
    assert p.anisotropy_rotation == pytest.approx(0.4, abs=1e-12)  # the larger roughness's direction
    swapped, _ = pbr_from_lobe(Lobe(**{**lobe.__dict__, "alpha": 0.08, "alpha_v": 0.3}), "conductor")
    assert swapped.anisotropy_rotation == pytest.approx(0.4 + np.pi / 2, abs=1e-12)
    wi, wo = random_directions(2000, np.random.default_rng(6))
    dv = anisotropic_ggx(wi, wo, 0.3, 0.08, 0.4)
    bare = Lobe(kd=(0.0,), ks=(1.0,), alpha=0.3, alpha_v=0.08, rotation=0.4, fresnel="none",
                masking="height_correlated").eval(wi, wo)[:, 0]
    # V_GGX_anisotropic as the extension writes it, unclamped (T at 0.4 from +x, B = N x T)
    c, sn = np.cos(0.4), np.sin(0.4)
    tl, bl = c * wi[:, 0] + sn * wi[:, 1], c * wi[:, 1] - sn * wi[:, 0]
    tv, bv = c * wo[:, 0] + sn * wo[:, 1], c * wo[:, 1] - sn * wo[:, 0]
    nl, nv = wi[:, 2], wo[:, 2]
    v = 0.5 / (nl * np.sqrt((0.3 * tv) ** 2 + (0.08 * bv) ** 2 + nv**2)
               + nv * np.sqrt((0.3 * tl) ** 2 + (0.08 * bl) ** 2 + nl**2))
    free = v < 1.0  # the spec clamps V to [0, 1]
    assert 0.2 < free.mean() < 1.0
    np.testing.assert_allclose(dv[free], bare[free], rtol=1e-9)
    np.testing.assert_allclose(dv[~free], bare[~free] / v[~free], rtol=1e-9)


def test_gltf_export_writes_the_extension(aniso_store: Path, tmp_path: Path) -> None:
    """The file holds KHR_materials_anisotropy; its values, read back with pygltflib and evaluated
    with the glTF reference BRDF, give the stated error, far below an isotropic lobe's. The
    extension clamps V to 1, which on these grazing samples (up to 80 deg) costs the highlight
    there: the gate refuses it against the exact fit, naming Mitsuba; --force writes it."""
    import pygltflib

    name = CASES[0][0]
    with pytest.raises(ExportGateError, match="better: --to mitsuba"):
        _export(aniso_store, name, "gltf", tmp_path / "refused.gltf")
    mat, (path,), samples = _export(aniso_store, name, "gltf", tmp_path / "a.gltf", force=True)
    doc = pygltflib.GLTF2().load(str(path))
    (m,) = doc.materials
    assert "KHR_materials_anisotropy" in doc.extensionsUsed
    ext = m.extensions["KHR_materials_anisotropy"]
    pbr = m.pbrMetallicRoughness
    back = PbrParams(tuple(pbr.baseColorFactor[:3]), pbr.metallicFactor, pbr.roughnessFactor,
                     anisotropy_strength=ext["anisotropyStrength"],
                     anisotropy_rotation=ext["anisotropyRotation"])
    assert back.metallic == 1.0
    assert samples.error_of(back.eval) == pytest.approx(mat.error, rel=1e-9)
    iso = PbrParams(back.base_color, 1.0, back.roughness)
    assert mat.error < 0.5 * samples.error_of(iso.eval)
    assert f"{mat.error:.6g}" in path.read_text() or repr(mat.error) in path.read_text()


def _inputs(node: object) -> dict:
    return {i.getName(): i for i in node.getInputs()}


def test_materialx_anisotropy_by_each_shading_model(aniso_store: Path, tmp_path: Path) -> None:
    """OpenPBR's specular_roughness_anisotropy and Standard Surface's specular_anisotropy, read back
    with MaterialX, give the glTF set's alpha_t and alpha_b by each model's own formula; both turn
    the tangent by the anisotropy rotation."""
    import MaterialX as mx  # noqa: N813

    name = CASES[0][0]
    mat, (path,), _ = _export(aniso_store, name, "materialx", tmp_path / "a.mtlx", force=True)
    at, ab = mat.pbr.alphas()
    doc = mx.createDocument()
    mx.readFromXmlFile(doc, str(path))
    op = _inputs(doc.getNode(f"{name}_open_pbr_shader"))
    r, a = op["specular_roughness"].getValue(), op["specular_roughness_anisotropy"].getValue()
    t = r * r * np.sqrt(2.0 / (1.0 + (1.0 - a) ** 2))  # NG_open_pbr_anisotropy
    assert (t, (1.0 - a) * t) == pytest.approx((at, ab), rel=2e-5)  # MaterialX writes 6 digits
    turn = doc.getNode(op["geometry_tangent"].getNodeName())
    rotate = doc.getNode(_inputs(turn)["in"].getNodeName())
    assert rotate.getCategory() == "rotate3d"
    deg = np.degrees(np.mod(mat.pbr.anisotropy_rotation, 2 * np.pi))
    assert _inputs(rotate)["amount"].getValue() == pytest.approx(deg, rel=1e-5)
    assert doc.getNode(_inputs(rotate)["axis"].getNodeName()).getCategory() == "normal"
    ss = _inputs(doc.getNode(f"{name}_standard_surface_shader"))
    r, a = ss["specular_roughness"].getValue(), ss["specular_anisotropy"].getValue()
    aspect = np.sqrt(1.0 - a)  # mx_roughness_anisotropy
    assert (r * r / aspect, r * r * aspect) == pytest.approx((at, ab), rel=2e-5)
    assert ss["specular_rotation"].getValue() * 360.0 == pytest.approx(deg, rel=1e-5)


def test_usd_is_isotropic_and_says_what_it_loses(aniso_store: Path, tmp_path: Path,
                                                  capsys: pytest.CaptureFixture) -> None:
    """UsdPreviewSurface has no anisotropy: the fit is refitted to one isotropic lobe, refused by
    the gate (its error far above the anisotropic fit's, Mitsuba named as better), and written with
    --force stating the loss in the file and on the command line."""
    name = CASES[0][0]
    with pytest.raises(ExportGateError, match="--to mitsuba"):
        _export(aniso_store, name, "usd", tmp_path / "a.usda")
    assert not (tmp_path / "a.usda").exists()
    code = main(["export", name, "--to", "usd", "-o", str(tmp_path / "b.usda"), "--force",
                 "--store", str(aniso_store)])
    assert code == 0
    out = capsys.readouterr().out
    assert "anisotropy lost: USD is isotropic" in " ".join(out.split())
    text = (tmp_path / "b.usda").read_text()
    assert "anisotropy lost" in text and "walter2007:ggx_schlick lobe refitted" in text


def test_ward_fit_is_refitted_to_the_anisotropic_lobe(aniso_store: Path, tmp_path: Path) -> None:
    """A Ward anisotropic fit (not the renderers' form) is refitted to the anisotropic renderer lobe
    (heitz2014, Mitsuba's first distribution), which on these data recovers the lobe that made
    them: alpha_u, alpha_v and the rotation of the truth (written as the same BRDF)."""
    name, _, au, av, rot = CASES[1]
    ward = {"kd": [0.0] * 3, "ks": [0.9] * 3, "alpha_u": au, "alpha_v": av, "rotation": rot}
    own = tmp_path / "ward.sqlite"  # the module's store stays as it is
    shutil.copy(aniso_store, own)
    with Store(own) as store:
        store.save_fit(name, record("ward1992:anisotropic", ward, 0.2), {"trace": np.zeros((1, 3))})
    mat, _, _ = _export(own, name, "mitsuba", tmp_path / "w.xml", model="ward1992:anisotropic")
    assert mat.refit is not None and mat.refit["model"] == "heitz2014:beckmann_conductor"
    lobe = mat.lobe.canonical()
    want = Lobe(kd=(0.0,), ks=(1.0,), alpha=au, alpha_v=av, rotation=rot).canonical()
    assert lobe.alphas == pytest.approx(want.alphas, rel=0.02)
    assert lobe.rotation == pytest.approx(want.rotation, abs=np.radians(1.0))
    assert mat.error < 0.02 * mat.data_rms


def test_targets_declare_what_anisotropy_they_take() -> None:
    """Each declaration says whether it expresses anisotropy; USD (UsdPreviewSurface has one
    roughness) is the one that takes a lobe only when it is isotropic."""
    from dataclasses import replace

    from brdfdb.export.targets import all_targets

    schlick = Lobe(kd=(0.0,) * 3, ks=(1.0,) * 3, alpha=0.1, alpha_v=0.3, rotation=0.2, distribution="ggx",
                   fresnel="schlick", f0=(0.9, 0.8, 0.5))
    conductor = replace(schlick, fresnel="conductor", eta=tuple(ETA), k=tuple(KAPPA), f0=())
    every = {t.name for t in all_targets()}
    assert {t.name for t in all_targets() if t.expresses(schlick)} == every - {"usd"}
    assert {t.name for t in all_targets() if t.expresses(conductor)} == {"mitsuba", "pbrt", "json"}
    assert {t.name for t in all_targets() if t.expresses(replace(schlick, alpha_v=None))} == every
    assert [t.name for t in all_targets() if not t.anisotropic] == ["usd"]


def test_mitsuba_python_form_carries_the_turn(aniso_store: Path, tmp_path: Path) -> None:
    """The ``.py`` form: ``BSDF`` and ``sample_scene(mi)``, loaded with ``mi.load_dict``, is the fit
    through Mitsuba's own shading frame (as the XML sample file)."""
    name, dist, au, av, rot = CASES[0]
    _, (path,), _ = _export(aniso_store, name, "mitsuba", tmp_path / "a.py")
    namespace: dict = {}
    exec(path.read_text(), namespace)  # our own writer's output
    scene = mi.load_dict(namespace["sample_scene"](mi))
    wi, wo = random_directions(200, np.random.default_rng(8))
    model, params = truth(dist, au, av, rot)
    expected = get_model(model).eval(params, wi, wo)
    got = _scene_f(scene, wi, wo)
    assert np.max(np.abs(got - expected) / np.maximum(expected, 1e-3)) < FLOAT32_RTOL


def test_beckmann_anisotropic_fit_for_a_ggx_target(aniso_store: Path, tmp_path: Path) -> None:
    """pbrt-v4 has only GGX: an anisotropic Beckmann fit is refitted to the anisotropic GGX lobe
    (heitz2014), not to an isotropic one; it finds the truth's roughnesses and rotation, and is
    written with both roughnesses. GGX's longer tails cannot be Beckmann's (seen: error 0.175
    against a data RMS of 0.98), so the gate refuses it and names Mitsuba, which is exact."""
    name, _, au, av, rot = CASES[1]
    with pytest.raises(ExportGateError, match="better: --to mitsuba"):
        _export(aniso_store, name, "pbrt", tmp_path / "refused.pbrt")
    mat, (path,), _ = _export(aniso_store, name, "pbrt", tmp_path / "b.pbrt", force=True)
    assert mat.refit is not None and mat.refit["model"] == "heitz2014:ggx_conductor"
    want = Lobe(kd=(0.0,), ks=(1.0,), alpha=au, alpha_v=av, rotation=rot).canonical()
    assert mat.lobe.canonical().alphas == pytest.approx(want.alphas, rel=0.1)
    assert mat.lobe.canonical().rotation == pytest.approx(want.rotation, abs=np.radians(2.0))
    text = path.read_text()
    assert '"float uroughness"' in text and '"float vroughness"' in text
