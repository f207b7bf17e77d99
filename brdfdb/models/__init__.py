"""The model registry that the CLI, fitter, report and exporters all read (DESIGN.md, Models).

Adding a model is adding one module and one line in ``_MODULES``.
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

__all__ = ["Geometry", "Model", "Param", "all_models", "get_model"]


def all_models() -> list[Model]:
    """Every registered model variant."""
    import importlib

    out: list[Model] = []
    for mod_name in _MODULES:
        mod = importlib.import_module(f"brdfdb.models.{mod_name}")
        out.extend(cls() for cls in mod.VARIANTS)
    return out


def get_model(key: str) -> Model:
    """Resolve ``name:variant`` or ``name`` (its first variant)."""
    models = all_models()
    for m in models:
        if key in (m.key, m.name):
            return m
    known = ", ".join(m.key for m in models)
    raise BrdfdbError(f"unknown model {key!r}; known models: {known}")
