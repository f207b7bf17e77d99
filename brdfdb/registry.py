"""Registries of named modules, each module imported on first use.

The readers (:mod:`brdfdb.io`), the models (:mod:`brdfdb.models`), the export targets
(:mod:`brdfdb.export.targets`) and the CLI's command modules each list their modules in one
table, a :class:`ModuleRegistry`; adding one is one new module and one line in that table.
Importing on first use keeps start-up light: ``brdfdb ls`` never imports pxr or MaterialX.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping
from types import ModuleType

from brdfdb.errors import BrdfdbError


class ModuleRegistry:
    """Names, in registration order, each of a module in ``package``.

    ``modules`` maps each name to its module's name in the package; a plain tuple of module
    names registers each under its own name. ``what`` names an entry in the error for an
    unknown one (``unknown format 'x'; known: rgl, merl, ...``).
    """

    def __init__(self, package: str, modules: Mapping[str, str] | tuple[str, ...], what: str) -> None:
        self.package = package
        self.what = what
        self._modules = dict(modules) if isinstance(modules, Mapping) else {m: m for m in modules}

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self._modules)

    def __iter__(self) -> Iterator[str]:
        return iter(self._modules)

    def __len__(self) -> int:
        return len(self._modules)

    def __contains__(self, name: object) -> bool:
        return name in self._modules

    def module_name(self, name: str) -> str:
        """The dotted name of ``name``'s module."""
        if name not in self._modules:
            raise BrdfdbError(f"unknown {self.what} {name!r}; known: {', '.join(self._modules)}")
        return f"{self.package}.{self._modules[name]}"

    def load(self, name: str) -> ModuleType:
        """The module registered as ``name`` (imported now if it was not yet)."""
        return importlib.import_module(self.module_name(name))

    def load_all(self) -> list[ModuleType]:
        """Every registered module, in registration order."""
        return [self.load(name) for name in self._modules]
