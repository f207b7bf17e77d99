"""Export targets declare themselves, in one registry; model facts come from the model classes."""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import pytest

from brdfdb.errors import BrdfdbError
from brdfdb.export import TARGETS, Lobe, all_targets, get_target
from brdfdb.export.convert import lobe_from_params
from brdfdb.export.facts import is_diffuse_only, is_renderer_lobe, model_of
from tests.conftest import REPO


def test_each_declaration_matches_its_registration() -> None:
    for name, target in zip(TARGETS, all_targets(), strict=True):
        assert target.name == name
        assert target.suffixes and all(s.startswith(".") for s in target.suffixes)
        assert set(target.distributions) <= {"beckmann", "ggx"} and target.distributions
        assert target.reference and callable(target.realise) and callable(target.write)
    assert {t.name for t in all_targets() if t.pbr} == {"gltf", "materialx", "usd"}
    assert {t.name for t in all_targets() if t.scene is not None} == {"mitsuba", "gltf"}


def test_unknown_target_is_one_line() -> None:
    with pytest.raises(BrdfdbError, match=r"unknown export target 'povray'; known: mitsuba, pbrt, gltf"):
        get_target("povray")


def test_cli_and_report_follow_the_declarations() -> None:
    from brdfdb.cli.export_cmds import export
    from brdfdb.reports.site import EXPORT_SUFFIX

    (to,) = (p for p in export.params if p.name == "target")
    assert list(to.type.choices) == list(TARGETS)
    assert {t.name: t.suffixes[0] for t in all_targets()} == EXPORT_SUFFIX


def test_what_a_target_expresses() -> None:
    ggx_schlick = Lobe(kd=(0.1,) * 3, ks=(0.5,) * 3, distribution="ggx", fresnel="schlick", f0=(0.04,) * 3)
    beckmann = Lobe(kd=(0.1,) * 3, ks=(0.5,) * 3, distribution="beckmann", fresnel="conductor",
                    eta=(1.5,) * 3, k=(0.0,) * 3)
    diffuse = Lobe(kd=(0.5,) * 3, ks=(0.0,) * 3)
    assert get_target("mitsuba").expresses(beckmann) and get_target("mitsuba").expresses(ggx_schlick)
    assert not get_target("pbrt").expresses(beckmann) and get_target("pbrt").expresses(ggx_schlick)
    assert get_target("gltf").expresses(ggx_schlick)
    assert not get_target("gltf").expresses(replace(ggx_schlick, fresnel="conductor"))
    assert all(t.expresses(diffuse) for t in all_targets())


def test_model_facts_come_from_the_classes() -> None:
    assert is_renderer_lobe(model_of("walter2007:beckmann_exact_schlick"))
    assert not is_renderer_lobe(model_of("cook_torrance1982:walter_beckmann"))  # V-groove masking
    assert not is_renderer_lobe(model_of("blinn1977:classic"))
    assert model_of("no_such_model:x") is None


def test_anisotropic_fits_map_one_to_one_two_lobe_fits_do_not() -> None:
    """An anisotropic heitz2014 fit (separable Smith GGX or Beckmann, alpha_u, alpha_v, rotation)
    maps to the anisotropic lobe as it is; Ward's anisotropic lobe (not a microfacet D with Smith
    masking) and two-lobe microfacet fits do not, nor Oren-Nayar, which has no specular lobe but is
    not Lambertian (they take the refit path)."""
    assert is_diffuse_only(model_of("lambert1760:default"))
    assert not is_diffuse_only(model_of("oren_nayar1994:qualitative"))
    aniso = {"kd": 0.0, "ks": 1.0, "alpha_u": 0.1, "alpha_v": 0.3, "rotation": 0.2, "F0": 0.04}
    assert is_renderer_lobe(model_of("heitz2014:ggx_schlick"))
    lobe, approx = lobe_from_params("heitz2014:ggx_schlick", aniso, 3)
    assert (lobe.alphas, lobe.rotation, lobe.isotropic, approx) == ((0.1, 0.3), 0.2, False, [])
    two = {"kd": 0.0, "ks1": 0.5, "ks2": 0.5, "m1": 0.05, "m2": 0.3, "F0": 0.04}
    ward = {"kd": 0.0, "ks": 0.5, "alpha_u": 0.1, "alpha_v": 0.3, "rotation": 0.2}
    for key, params in (("ward1992:anisotropic", ward), ("ngan2005:ggx_schlick", two),
                        ("oren_nayar1994:qualitative", {"kd": 0.5, "sigma": 0.3})):
        assert not is_renderer_lobe(model_of(key))
        assert lobe_from_params(key, params, 3) is None


#: Ways of reading a model's facts from its registry key, which the export must not use.
KEY_PARSING = re.compile(r'rpartition\(|\.partition\(":"\)|":ggx"|endswith\("schlick|startswith\("walter|'
                         r'"walter2007:|"lambert1760:|"cook_torrance1982:')


def test_export_never_parses_model_keys() -> None:
    for path in sorted((REPO / "brdfdb" / "export").glob("*.py")):
        hits = [line for line in path.read_text().splitlines() if KEY_PARSING.search(line)]
        assert not hits, f"{path.name}: {hits}"


def test_scene_formats_come_from_the_declarations(tmp_path: Path) -> None:
    from brdfdb.export.targets import scene_target

    assert scene_target(tmp_path / "a.XML").name == "mitsuba"
    assert scene_target(tmp_path / "a.glb").name == "gltf"
    with pytest.raises(BrdfdbError, match=r"a\.usda: unknown scene format; expected Mitsuba \.xml or glTF "
                                          r"\.gltf/\.glb$"):
        scene_target(tmp_path / "a.usda")
