"""``brdfdb export``: one material to a renderer's file, or a scene with its materials filled in."""

from __future__ import annotations

from pathlib import Path

import click

from brdfdb.cli.common import console, resolve_store_path, safe_text, store_option
from brdfdb.errors import BrdfdbError
from brdfdb.export import TARGETS, export_material
from brdfdb.export.scene import DEFAULT_TOLERANCE, fill_scene, parse_tolerance
from brdfdb.store import Store


def register(group: click.Group) -> None:
    group.add_command(export)


@click.command()
@click.argument("name", required=False)
@click.option("--to", "target", type=click.Choice(list(TARGETS)), help="Target renderer or format.")
@click.option("-o", "--output", "output", required=True, type=click.Path(path_type=Path),
              help="Output file (one material) or folder (--scene).")
@click.option("--model", help="Fit to export (model key or name) [default: the lowest-error fit]")
@click.option("--direct", is_flag=True,
              help="Map by formula (e.g. Blinn-Phong n -> Beckmann alpha) instead of refitting.")
@click.option("--scene", type=click.Path(dir_okay=False, path_type=Path),
              help="Mitsuba .xml or glTF .gltf/.glb scene whose materials are 'brdfdb:NAME' references.")
@click.option("--tolerance", default=f"{DEFAULT_TOLERANCE:.0%}",
              help="--scene: extra error allowed for a simpler material, as a share of the data's RMS.")
@click.option("--seed", type=int, default=0, help="Seed of any refit.")
@store_option
def export(name: str | None, target: str | None, output: Path, model: str | None, direct: bool,
           scene: Path | None, tolerance: str, seed: int, store_path: str | None) -> None:
    """Export NAME's fit to a renderer (--to), or fill a scene's materials (--scene)."""
    with Store(resolve_store_path(store_path), read_only=True) as store:
        if scene is not None:
            if name or target or model or direct:
                raise BrdfdbError("--scene takes no NAME, --to, --model or --direct (the scene decides)")
            result = fill_scene(store, scene, output, parse_tolerance(tolerance), seed)
            for ref, mat in result.materials.items():
                console.print(f"{safe_text(ref)}: {mat.form} ({mat.kind}) from {mat.source_model}, "
                              f"error {mat.error:.4g} (data RMS {mat.data_rms:.4g})")
            console.print(f"wrote {safe_text(result.scene)} and {len(result.records)} material records")
            return
        if not name or not target:
            raise BrdfdbError("give NAME and --to TARGET (or --scene SCENE)")
        mat, paths = export_material(store, name, target, output, model=model, direct=direct, seed=seed)
        for line in mat.summary_lines():
            console.print(safe_text(line))
        console.print(f"wrote {', '.join(safe_text(p) for p in paths)}")
