"""The registry: every registered model is well declared, resolvable and consistent with its lobes."""

from __future__ import annotations

import importlib
import re

import numpy as np
import pytest

from brdfdb.errors import BrdfdbError
from brdfdb.models import MODULES, all_models, get_model

MODELS = all_models()
KEYS = [m.key for m in MODELS]
CATEGORIES = {"simplistic", "heuristic", "simulation", "renderer", "empirical"}


def test_keys_unique_and_ours_present() -> None:
    assert len(KEYS) == len(set(KEYS))
    assert {"lambert1760:default", "phong1975:classic", "phong1975:normalized",
            "blinn1977:classic", "blinn1977:normalized"} <= set(KEYS)


@pytest.mark.parametrize("mod_name", MODULES)
def test_module_named_by_author_and_year_with_parameter_table(mod_name: str) -> None:
    assert re.fullmatch(r"[a-z_]+\d{4}", mod_name)
    mod = importlib.import_module(f"brdfdb.models.{mod_name}")
    assert mod.VARIANTS and all(cls.name == mod_name for cls in mod.VARIANTS)
    assert "Parameters" in (mod.__doc__ or "") and "References" in (mod.__doc__ or "")


@pytest.mark.parametrize("key", KEYS)
def test_declarations(key: str) -> None:
    m = get_model(key)
    assert m.category in CATEGORIES and m.title and m.reference and type(m).__doc__
    names = [p.name for p in m.params]
    assert len(names) == len(set(names))
    for p in m.params:
        assert np.isfinite([p.lower, p.upper]).all() and p.lower <= p.default <= p.upper, p
        assert p.unit and p.guide
        assert not (p.log_scale and p.lower < 0), p
        assert not (p.linear and p.log_scale), p  # linear parameters are solved, not searched


@pytest.mark.parametrize("key", KEYS)
def test_lobes_cover_exactly_the_linear_params(key: str) -> None:
    m = get_model(key)
    wi = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [0.0, 0.6, -0.8]])
    wo = np.array([[0.28, 0.0, 0.96], [-0.6, 0.0, 0.8], [0.0, 0.0, 1.0]])
    params = m.defaults()
    geom = m.prepare(wi, wo)
    lobes = m.lobes(params, geom)
    assert set(lobes) - {None} == {p.name for p in m.params if p.linear}
    total = sum(b * (1.0 if k is None else params[k]) for k, b in lobes.items())
    np.testing.assert_allclose(np.where(geom.mask[:, None], total, 0.0), m.eval(params, wi, wo), rtol=1e-14)


def test_name_resolves_to_first_variant() -> None:
    assert get_model("phong1975").key == "phong1975:classic"
    assert get_model("lambert1760").key == "lambert1760:default"


def test_unknown_model_names_the_known_ones() -> None:
    expect = r"unknown model 'phong2'; known models: .*phong1975:classic"
    with pytest.raises(BrdfdbError, match=expect) as exc:
        get_model("phong2")
    assert "\n" not in str(exc.value)


def test_aliases_resolve_to_registered_keys() -> None:
    from brdfdb.models import ALIASES

    for alias, key in ALIASES.items():
        assert get_model(alias).key == key
        assert get_model(alias.upper()).key == key  # users type them in any case


@pytest.mark.parametrize("key", KEYS)
def test_facts_are_declared_and_agree_with_the_parameters(key: str) -> None:
    """Exporters and reports read these attributes, never the key (DESIGN.md, Models)."""
    from brdfdb.models.base import FACTS

    m = get_model(key)
    for attr, values in FACTS.items():
        assert getattr(m, attr) in values, (key, attr)
    names = {p.name for p in m.params}
    fresnel = ("conductor" if {"eta", "kappa"} <= names else "schlick" if "F0" in names
               else "dielectric" if "eta" in names else "none")
    assert m.fresnel == fresnel
    microfacet = m.specular_lobe == "microfacet"
    roughness = bool({"m", "alpha_u", "m1"} & names)
    assert microfacet == (m.distribution != "none") == (m.masking != "none")
    assert roughness or not microfacet
    assert microfacet == np.isfinite(m.ks_to_walter)
    assert m.isotropic == ("rotation" not in names)


def test_variant_classes_are_written_out() -> None:
    """Every variant class is a ``class`` statement in its module (grep finds it), none made by type()."""
    import inspect

    for mod_name in MODULES:
        mod = importlib.import_module(f"brdfdb.models.{mod_name}")
        source = inspect.getsource(mod)
        for cls in mod.VARIANTS:
            assert f"\nclass {cls.__name__}(" in source and getattr(mod, cls.__name__) is cls


def test_models_depend_only_on_the_ground_floor() -> None:
    """brdfdb/models imports only itself, errors, safemath, geometry and the registry helper (which
    imports only errors: tests/test_registry.py); no model module imports another model module
    (shared pieces have modules of their own)."""
    import ast
    from pathlib import Path

    import brdfdb.models

    allowed = ("brdfdb.models", "brdfdb.errors", "brdfdb.safemath", "brdfdb.geometry", "brdfdb.registry")
    for path in Path(brdfdb.models.__file__).parent.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("brdfdb"):
                assert node.module.startswith(allowed), (path.name, node.module)
                assert node.module.rpartition(".")[2] not in MODULES or path.stem == "__init__", (
                    path.name, node.module)
            if isinstance(node, ast.Import):
                assert not any(a.name.startswith("brdfdb") and not a.name.startswith(allowed)
                               for a in node.names), path.name
