"""``brdfdb export``: one material to a renderer's file, or a scene with its materials filled in."""

from __future__ import annotations

from pathlib import Path

import click

from brdfdb.cli.common import console, printable, resolve_store_path, safe_text, store_option, text_callback
from brdfdb.errors import BrdfdbError
from brdfdb.export import GATE_FACTOR, TARGETS, library_warnings
from brdfdb.export.scene import DEFAULT_TOLERANCE, parse_tolerance
from brdfdb.jobs.export import export_one, fill_scene_from
from brdfdb.jobs.stores import check_readable


def register(group: click.Group) -> None:
    group.add_command(export)


@click.command()
@click.argument("name", required=False, callback=text_callback("measurement name"))
@click.option("--to", "target", type=click.Choice(list(TARGETS)), help="Target renderer or format.")
@click.option("-o", "--output", "output", required=True, type=click.Path(path_type=Path),
              help="Output file (one material) or folder (--scene).")
@click.option("--model", callback=text_callback("--model"),
              help="Fit to export: what 'fit --models' takes (lambert, cook-torrance, a key or "
                   "a model name) [default: the lowest-error colour fit]")
@click.option("--direct", is_flag=True,
              help="Map by formula (e.g. Blinn-Phong n -> Beckmann alpha) instead of refitting.")
@click.option("--scene", type=click.Path(dir_okay=False, path_type=Path),
              help="Mitsuba .xml or glTF .gltf/.glb scene whose materials are 'brdfdb:NAME' references.")
@click.option("--tolerance", default=f"{DEFAULT_TOLERANCE:.0%}",
              help="--scene: extra error allowed for a simpler material, as a share of the data's RMS.")
@click.option("--seed", type=int, default=0, help="Seed of any refit.")
@click.option("--force", is_flag=True,
              help=f"Write a material that fails the export gate (error above {GATE_FACTOR:g} x the source "
                   "fit's, or no better than black), with a warning.")
@store_option
def export(name: str | None, target: str | None, output: Path, model: str | None, direct: bool,
           scene: Path | None, tolerance: str, seed: int, force: bool, store_path: str | None) -> None:
    """Export NAME's fit to a renderer (--to), or fill a scene's materials (--scene)."""
    with library_warnings() as messages:  # libraries' Python warnings, as our own lines
        _export(name, target, output, model, direct, scene, tolerance, seed, force, store_path)
    for message in messages:
        click.echo(f"brdfdb: warning: {message}", err=True)


def _export(name: str | None, target: str | None, output: Path, model: str | None, direct: bool,
            scene: Path | None, tolerance: str, seed: int, force: bool, store_path: str | None) -> None:
    location = resolve_store_path(store_path)
    check_readable(location)  # the store's error first, as before any argument check
    if scene is not None:
        if name or target or model or direct:
            raise BrdfdbError("--scene takes no NAME, --to, --model or --direct (the scene decides)")
        result = fill_scene_from(location, scene, output, parse_tolerance(tolerance), seed, force=force)
        for ref, mat in result.materials.items():
            console.print(f"{safe_text(ref)}: {mat.form} ({mat.kind}), {safe_text(result.choices[ref])}; "
                          f"error {mat.error:.4g} (source fit {mat.source_error:.4g}, data RMS "
                          f"{mat.data_rms:.4g})")
        console.print(f"wrote {safe_text(result.scene)} and {len(result.records)} material records")
        for problem in result.problems:
            click.echo(f"brdfdb: warning: {printable(problem)}", err=True)
        return
    if not name or not target:
        raise BrdfdbError("give NAME and --to TARGET (or --scene SCENE)")
    mat, paths = export_one(location, name, target, output, model=model, direct=direct, seed=seed,
                            force=force)
    for line in mat.summary_lines():
        console.print(safe_text(line))
    console.print(f"wrote {', '.join(safe_text(p) for p in paths)}")
    for warning in mat.warnings:
        click.echo(f"brdfdb: warning: {printable(warning)}", err=True)
