"""The export job: a store opened read-only, one material exported or a scene filled.

The export layer (:mod:`brdfdb.export`) takes the opened store's records and measurements and
may refit (a target's own parameters, fitted to the measurement); it never opens a store.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from brdfdb.jobs.stores import open_store


def export_one(location: str | Path, name: str, target: str, output: Path,
               **options: Any) -> tuple[Any, list[Path]]:
    """``brdfdb export NAME --to TARGET``: the exported material and the files written."""
    from brdfdb.export import export_material

    with open_store(location, read_only=True) as store:
        return export_material(store, name, target, output, **options)


def fill_scene_from(location: str | Path, scene: Path, output: Path, tolerance: float, seed: int,
                    force: bool = False) -> Any:
    """``brdfdb export --scene``: the scene's ``brdfdb:`` references filled from the store."""
    from brdfdb.export.scene import fill_scene

    with open_store(location, read_only=True) as store:
        return fill_scene(store, scene, output, tolerance, seed, force=force)
