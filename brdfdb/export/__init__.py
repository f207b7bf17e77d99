"""Export fitted materials to renderers (one module per target) and fill them into scenes.

Public API::

    from brdfdb.export import export_material, TARGETS
    mat, paths = export_material(store, "cayman", "mitsuba", "cayman.xml")

Each target module has ``realise(lobe) -> (lobe, approximations, notes)`` (what the target can
express of a lobe, exactly or with stated approximations) and ``write(material, path)``.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from types import ModuleType

from brdfdb.errors import BrdfdbError
from brdfdb.export.material import ExportMaterial, Lobe, PbrParams, Samples, build

#: target name -> module in brdfdb.export
TARGETS: dict[str, str] = {
    "mitsuba": "mitsuba", "pbrt": "pbrt", "gltf": "gltf", "materialx": "materialx", "usd": "usd",
    "json": "json_export",
}

__all__ = ["TARGETS", "ExportMaterial", "Lobe", "PbrParams", "Samples", "build", "export_material",
           "target_module"]


def target_module(target: str) -> ModuleType:
    if target not in TARGETS:
        raise BrdfdbError(f"unknown export target {target!r}; known: {', '.join(TARGETS)}")
    return importlib.import_module(f"brdfdb.export.{TARGETS[target]}")


def export_material(store, name: str, target: str, path: str | Path, model: str | None = None,
                    direct: bool = False, seed: int = 0) -> tuple[ExportMaterial, list[Path]]:
    """Export the stored fit of ``name`` to ``target`` at ``path``; returns the material and files written."""
    module = target_module(target)
    mat = build(store.load(name), store.fits(name), target, model=model, direct=direct, seed=seed)
    return mat, module.write(mat, Path(path))
