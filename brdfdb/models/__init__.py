"""The model registry that the CLI, fitter, report and exporters all read (DESIGN.md, Models).

Adding a model is adding one module and one line in ``_MODULES``. Keys are ``name:variant``;
a bare module name means its first variant, and :data:`ALIASES` holds the short names users
type (``--models lambert,phong,blinn-phong,cook-torrance``). The empirical model (a stored
measurement as a BRDF) is listed too, but needs a measurement before it can be evaluated.
"""

from __future__ import annotations

from brdfdb.errors import BrdfdbError
from brdfdb.models.base import Geometry, Model, Param

_MODULES: tuple[str, ...] = (
    "lambert1760",
    "phong1975",
    "blinn1977",
    "cook_torrance1982",
    "walter2007",
)

#: Short names for the classic forms (resolved by :func:`get_model` only).
ALIASES: dict[str, str] = {
    "lambert": "lambert1760:default",
    "phong": "phong1975:classic",
    "blinn-phong": "blinn1977:classic",
    "blinn": "blinn1977:classic",
    "cook-torrance": "cook_torrance1982:beckmann_schlick",
    "ggx": "walter2007:ggx_conductor",
    "beckmann": "walter2007:beckmann_conductor",
    "empirical": "empirical:interpolated",
}

__all__ = ["ALIASES", "Geometry", "Model", "Param", "all_models", "get_model", "listed_models"]


def all_models() -> list[Model]:
    """Every registered model variant."""
    import importlib

    out: list[Model] = []
    for mod_name in _MODULES:
        mod = importlib.import_module(f"brdfdb.models.{mod_name}")
        out.extend(cls() for cls in mod.VARIANTS)
    return out


def listed_models() -> list[Model]:
    """Every parametric model variant, then the empirical model (unbound), for listings."""
    from brdfdb.models.empirical import Empirical

    return [*all_models(), Empirical()]


def get_model(key: str) -> Model:
    """Resolve an alias, ``name:variant`` or ``name`` (its first variant)."""
    key = ALIASES.get(key.strip().lower(), key.strip())
    models = listed_models()
    for m in models:
        if key in (m.key, m.name):
            return m
    known = ", ".join(m.key for m in models)
    raise BrdfdbError(f"unknown model {key!r}; known models: {known}; aliases: {', '.join(ALIASES)}")
