"""Every export the shared data and the samples give, as digests: a before/after check of a refactor.

Run from the repository root (it is a tool, not a test: a full run refits about a hundred
materials and takes minutes)::

    python -m tests.export.snapshot before.json          # on the old commit
    python -m tests.export.snapshot after.json --compare before.json

For every material, every stored fit (and the default choice), every target, with and without
``--direct``, it records the sha256 of each file written, or the error's text (the export gate's
included; a gated export is then written with ``force`` too), and it fills one Mitsuba and one
glTF scene. ``--compare`` prints each difference and exits 1 if there is any. Outputs go to one
fixed folder (scene fills write absolute paths of the input's folder into the scene).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import sys
from pathlib import Path
from typing import Any

import numpy as np

from brdfdb import io as bio
from brdfdb.errors import BrdfdbError
from brdfdb.store import Store
from tests.conftest import REPO, SHARED_DATA
from tests.export.conftest import FITS, record

#: Fixed folders: file contents must not depend on where a run writes.
WORK = Path("/tmp/brdfdb-export-snapshot")
TARGETS = ("mitsuba", "pbrt", "gltf", "materialx", "usd", "json")
SUFFIX = {"mitsuba": ".xml", "pbrt": ".pbrt", "gltf": ".gltf", "materialx": ".mtlx", "usd": ".usda",
          "json": ".json"}
#: Fits added to the shared ones, so that every conversion branch (direct maps of Phong,
#: Blinn-Phong and Cook-Torrance, exact-masking Beckmann, dielectric and Schlick walter2007) runs.
EXTRA: dict[str, list[dict[str, Any]]] = {
    "acryl_blue": [
        {"model": "cook_torrance1982:beckmann",
         "params": {"kd": [0.02, 0.05, 0.2], "ks": [0.05] * 3, "m": 0.05, "eta": [1.5] * 3,
                    "kappa": [0.0] * 3}},
        {"model": "phong1975:classic", "params": {"kd": [0.02, 0.05, 0.2], "ks": [0.5] * 3, "n": 300.0}},
        {"model": "blinn1977:classic", "params": {"kd": [0.02, 0.05, 0.2], "ks": [0.5] * 3, "n": 900.0}}],
    "garnet_red": [
        {"model": "cook_torrance1982:walter_gaussian_schlick",
         "params": {"kd": [0.08, 0.01, 0.01], "ks": [0.9] * 3, "m": 0.06, "F0": [0.04] * 3}},
        {"model": "walter2007:beckmann_exact_schlick",
         "params": {"kd": [0.08, 0.01, 0.01], "ks": [0.9] * 3, "m": 0.06, "F0": [0.05] * 3}}],
    "cayman": [
        {"model": "cook_torrance1982:beckmann_schlick",
         "params": {"kd": [0.0, 0.04, 0.064], "ks": [0.2] * 3, "m": 0.006, "F0": [1e-18] * 3}}],
    "matte_clay": [
        {"model": "lambert1760:default", "params": {"kd": [0.42, 0.27, 0.18]}},
        {"model": "walter2007:ggx_dielectric",
         "params": {"kd": [0.4, 0.25, 0.17], "ks": [0.05] * 3, "m": 0.3, "eta": 1.5}}],
    "satin_paint": [
        {"model": "phong1975:normalized", "params": {"kd": [0.3, 0.2, 0.1], "ks": [0.2] * 3, "n": 40.0}},
        {"model": "walter2007:beckmann_schlick",
         "params": {"kd": [0.3, 0.2, 0.1], "ks": [0.5] * 3, "m": 0.2, "F0": [0.04] * 3}}],
    "red_lacquer": [
        {"model": "blinn1977:normalized", "params": {"kd": [0.3, 0.02, 0.02], "ks": [0.3] * 3, "n": 200.0}}],
    "blue_plastic": [  # spectral: every export refuses it
        {"model": "lambert1760:default", "params": {"kd": [0.2] * 31}}],
}
SAMPLE_FILES = ("matte_clay.astm", "satin_paint.bsdf", "red_lacquer.csv", "blue_plastic.astm")


def build_store(path: Path) -> None:
    with Store(path) as store:
        files = [f for f in sorted(SHARED_DATA.glob("*/*")) if f.suffix in (".astm", ".bsdf")]
        for f in [*files, *(REPO / "samples" / s for s in SAMPLE_FILES)]:
            store.ingest(bio.read_measurement(f))
        for name in store.names():
            for fit in [*FITS.get(name, []), *EXTRA.get(name, [])]:
                rec = record(fit["model"], fit["params"], fit.get("error", 0.5))
                if len(fit["params"]["kd"]) != 3:
                    rec["channels"] = [f"c{i}" for i in range(len(fit["params"]["kd"]))]
                store.save_fit(name, rec, {"trace": np.zeros((1, 3))})


def digest(paths: list[Path]) -> list[str]:
    return [f"{p.name} {hashlib.sha256(p.read_bytes()).hexdigest()}" for p in paths]


def one(store: Store, name: str, target: str, out: Path, model: str | None, direct: bool,
        shared: dict[str, Any]) -> dict[str, Any]:
    from brdfdb.export import ExportGateError, export_material

    entry: dict[str, Any] = {}
    try:
        mat, paths = export_material(store, name, target, out, model=model, direct=direct, **shared)
        entry["files"] = digest(paths)
        entry["warnings"] = mat.warnings
    except ExportGateError as exc:
        entry["gate"] = str(exc)
        mat, paths = export_material(store, name, target, out, model=model, direct=direct, force=True,
                                     **shared)
        entry["forced"] = digest(paths)
        entry["warnings"] = mat.warnings
    except BrdfdbError as exc:
        entry["error"] = f"{type(exc).__name__}: {exc}"
    return entry


def scenes(store: Store) -> dict[str, Any]:
    from brdfdb.export.scene import fill_scene

    src = WORK / "scene-input"
    src.mkdir(parents=True)
    (src / "scene.xml").write_text(
        '<scene version="3.0.0">\n  <bsdf type="diffuse" id="brdfdb:paper_white_rgb"/>\n'
        '  <shape type="obj"><string name="filename" value="mesh.obj"/><ref id="brdfdb:cayman"/></shape>\n'
        '  <shape type="sphere"><ref id="brdfdb:colodur_napoli_4f_rgb"/></shape>\n</scene>\n')
    (src / "scene.gltf").write_text(json.dumps({
        "asset": {"version": "2.0"}, "materials": [{"name": "brdfdb:garnet_red"}, {"name": "other"},
                                                   {"name": "x", "extras": {"brdfdb": "matte_clay"}}]}))
    out: dict[str, Any] = {}
    for scene in ("scene.xml", "scene.gltf"):
        for force in (False, True):
            folder = WORK / f"scene-out-{scene}-{force}"
            try:
                result = fill_scene(store, src / scene, folder, force=force)
                out[f"{scene} force={force}"] = {
                    "files": digest([result.scene, *result.records]), "choices": result.choices,
                    "problems": result.problems}
            except BrdfdbError as exc:
                out[f"{scene} force={force}"] = {"error": str(exc)}
    return out


def session_of_one_material() -> dict[str, Any]:
    """``session=`` sharing one material's refits (what a process-wide refit cache gave before)."""
    try:
        from brdfdb.export import ExportSession
    except ImportError:  # a tree from before export sessions: refits were cached per process
        return {}
    return {"session": ExportSession()}


def _model(record: Any) -> str:
    """A stored fit's model key: typed records (FitRecord) and, in older trees, dicts."""
    return record.model if hasattr(record, "model") else record["model"]


def snapshot() -> dict[str, Any]:
    if WORK.exists():
        shutil.rmtree(WORK)
    WORK.mkdir()
    build_store(WORK / "brdfdb.sqlite")
    result: dict[str, Any] = {}
    with Store(WORK / "brdfdb.sqlite", read_only=True) as store:
        for name in store.names():
            shared = session_of_one_material()
            models = [None, *dict.fromkeys(_model(r) for r in store.fits(name))]
            for model in models:
                for target in TARGETS:
                    for direct in (False, True):
                        out = WORK / "out" / f"{name}{SUFFIX[target]}"
                        out.parent.mkdir(exist_ok=True)
                        key = f"{name} {model} {target} direct={direct}"
                        result[key] = one(store, name, target, out, model, direct, shared)
                        print(key, "->", next(iter(result[key])), flush=True)
        result["scenes"] = scenes(store)
    return result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("output", type=Path)
    parser.add_argument("--compare", type=Path)
    args = parser.parse_args()
    result = snapshot()
    args.output.write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
    if args.compare is None:
        return 0
    before = json.loads(args.compare.read_text())
    diffs = [k for k in sorted(set(before) | set(result)) if before.get(k) != result.get(k)]
    for k in diffs:
        print(f"DIFFERS: {k}\n  before: {before.get(k)}\n  after:  {result.get(k)}")
    print(f"{len(result)} entries, {len(diffs)} differ")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
