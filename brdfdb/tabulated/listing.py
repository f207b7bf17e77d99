"""Every model a user can name: the registry's parametric models, then the empirical model.

The registry (:mod:`brdfdb.models`) lists formulas only; the CLI's ``models``, ``eval`` and
``check-stability`` list and resolve through here.
"""

from __future__ import annotations

from brdfdb.models import ALIASES, all_models, resolve_model
from brdfdb.models.base import Model
from brdfdb.tabulated.empirical import Empirical

#: Short names of the tabulated models, after the registry's :data:`brdfdb.models.ALIASES`.
TABULATED_ALIASES: dict[str, str] = {"empirical": "empirical:interpolated"}


def listed_models() -> list[Model]:
    """Every parametric model variant, then the empirical model (unbound), for listings."""
    return [*all_models(), Empirical()]


def get_model(key: str) -> Model:
    """Resolve an alias, ``name:variant`` or ``name`` among the parametric models and the empirical one."""
    return resolve_model(key, listed_models(), {**ALIASES, **TABULATED_ALIASES})
