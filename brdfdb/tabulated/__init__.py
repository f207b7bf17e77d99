"""BRDFs given as tables rather than formulas: a measurement interpolated (the empirical model) and
the RGL files' warped tables (Dupuy & Jakob 2018).

They sit above :mod:`brdfdb.models` (the empirical model is a :class:`~brdfdb.models.base.Model`)
and below :mod:`brdfdb.io` (the RGL reader resamples its file through :mod:`brdfdb.tabulated.rgl`).
This package also lists every model a user can name: the registry's parametric models and the
empirical one (:func:`listed_models`, :func:`get_model`).
"""

from __future__ import annotations

from brdfdb.models import ALIASES, all_models, resolve_model
from brdfdb.models.base import Model
from brdfdb.tabulated.empirical import Empirical

#: Short names of the tabulated models, after the registry's :data:`brdfdb.models.ALIASES`.
TABULATED_ALIASES: dict[str, str] = {"empirical": "empirical:interpolated"}

__all__ = ["TABULATED_ALIASES", "Empirical", "get_model", "listed_models"]


def listed_models() -> list[Model]:
    """Every parametric model variant, then the empirical model (unbound), for listings."""
    return [*all_models(), Empirical()]


def get_model(key: str) -> Model:
    """Resolve an alias, ``name:variant`` or ``name`` among the parametric models and the empirical one."""
    return resolve_model(key, listed_models(), {**ALIASES, **TABULATED_ALIASES})
