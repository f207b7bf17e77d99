"""The model registry that the CLI, fitter, report and exporters all read (DESIGN.md, Models).

Adding a model is adding one module and one line in :data:`MODULES`. Keys are ``name:variant``;
a bare module name means its first variant, and :data:`ALIASES` holds the short names users
type (``--models lambert,phong,blinn-phong,cook-torrance``). The empirical model (a stored
measurement as a BRDF) is not a formula and lives in :mod:`brdfdb.tabulated`;
:mod:`brdfdb.tabulated.listing` lists it after these.

This package depends only on the ground floor (errors, safe maths, geometry, the registry).
"""

from __future__ import annotations

from brdfdb.errors import BrdfdbError
from brdfdb.models.base import Geometry, Model, Param
from brdfdb.registry import ModuleRegistry

#: The model modules, each with its ``VARIANTS`` (the registry: one line per model).
MODULES = ModuleRegistry("brdfdb.models", (
    "lambert1760",
    "phong1975",
    "blinn1977",
    "cook_torrance1982",
    "walter2007",
    "heitz2014",
    "ward1992",
    "oren_nayar1994",
    "ngan2005",
    "lafortune1997",
    "ashikhmin_shirley2000",
), "model module")

#: Short names for the classic forms (resolved by :func:`get_model` only).
ALIASES: dict[str, str] = {
    "lambert": "lambert1760:default",
    "phong": "phong1975:classic",
    "blinn-phong": "blinn1977:classic",
    "blinn": "blinn1977:classic",
    "cook-torrance": "cook_torrance1982:beckmann_schlick",
    "ggx": "walter2007:ggx_conductor",
    "beckmann": "walter2007:beckmann_conductor",
    "oren-nayar": "oren_nayar1994:qualitative",
    "ward": "ward1992:isotropic",
}

__all__ = ["ALIASES", "MODULES", "Geometry", "Model", "Param", "all_models", "get_model", "resolve_model",
           "resolve_models"]


def all_models() -> list[Model]:
    """Every registered model variant."""
    return [cls() for mod in MODULES.load_all() for cls in mod.VARIANTS]


def get_model(key: str) -> Model:
    """Resolve an alias, ``name:variant`` or ``name`` (its first variant) among the parametric models."""
    return resolve_model(key, all_models(), ALIASES)


def resolve_models(text: str) -> list[str]:
    """Registry keys of a comma-separated list of aliases or keys (``fit --models``, ``export --model``)."""
    keys = [get_model(item).key for item in (t.strip() for t in text.split(",")) if item]
    if not keys:
        raise BrdfdbError("--models: no model given")
    return keys


def resolve_model(key: str, models: list[Model], aliases: dict[str, str]) -> Model:
    """``key`` (an alias, ``name:variant`` or ``name``) among ``models``; the error names them all."""
    key = aliases.get(key.strip().lower(), key.strip())
    for m in models:
        if key in (m.key, m.name):
            return m
    known = ", ".join(m.key for m in models)
    raise BrdfdbError(f"unknown model {key!r}; known models: {known}; aliases: {', '.join(aliases)}")
