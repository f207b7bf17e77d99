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
from brdfdb.export.material import (
    ExportMaterial,
    Lobe,
    PbrParams,
    Samples,
    build,
    choose_fit,
    diffuse_fit,
    finish,
    gate_problem,
    lobe_from_params,
)

#: target name -> module in brdfdb.export
TARGETS: dict[str, str] = {
    "mitsuba": "mitsuba", "pbrt": "pbrt", "gltf": "gltf", "materialx": "materialx", "usd": "usd",
    "json": "json_export",
}

__all__ = [
    "TARGETS",
    "ExportGateError",
    "ExportMaterial",
    "Lobe",
    "PbrParams",
    "Samples",
    "build",
    "export_material",
    "target_module",
]

#: Targets tried as alternatives when an export fails the gate (renderers, most expressive first).
ALTERNATIVE_TARGETS = ("mitsuba", "pbrt", "gltf")


class ExportGateError(BrdfdbError):
    """An exported material failed the export gate (see :func:`brdfdb.export.material.gate_problem`)."""


def target_module(target: str) -> ModuleType:
    if target not in TARGETS:
        raise BrdfdbError(f"unknown export target {target!r}; known: {', '.join(TARGETS)}")
    return importlib.import_module(f"brdfdb.export.{TARGETS[target]}")


def export_material(store, name: str, target: str, path: str | Path, model: str | None = None,
                    direct: bool = False, seed: int = 0,
                    force: bool = False) -> tuple[ExportMaterial, list[Path]]:
    """Export the stored fit of ``name`` to ``target`` at ``path``; returns the material and files written.

    The export gate: a material that fails :func:`~brdfdb.export.material.gate_problem` is not
    written (:class:`ExportGateError`, naming the better options found) unless ``force``, which
    writes it with the problem stated in the file and in ``mat.warnings``.
    """
    module = target_module(target)
    check_output(path)  # a planted link or a missing folder is refused before a (slow) refit
    m, records = store.load(name), store.fits(name)
    samples = Samples(m, max_theta_deg=choose_fit(records, name, model).get("max_theta_deg"))  # the fit's cut
    mat = build(m, records, target, model=model, direct=direct, seed=seed, samples=samples)
    problem = gate_problem(mat)
    if problem is not None:
        how = " (--direct)" if direct else ""
        what = f"the {target} export of {name!r} from its {mat.source_model} fit{how}"
        if not force:
            better = better_options(m, records, target, mat, model, direct, seed, samples)
            hint = f"; better: {'; '.join(better)}" if better else \
                "; no better option found among the stored fits"
            raise ExportGateError(f"{what}: {problem}{hint}; nothing written (--force writes it anyway)")
        mat.warnings.append(f"{what}: {problem}; written because of --force (without it the export is "
                            "refused and better options are named)")
        mat.notes.append(f"WARNING (written with --force): {problem}")
    return mat, module.write(mat, Path(path))


def check_output(path: str | Path) -> None:
    """Refuse an output file that is a link, a folder, or in a missing folder (brdfdb.safeio)."""
    from brdfdb.safeio import for_file

    root = for_file(path)
    root.check(root.path / Path(path).name)


def better_options(m, records: list[dict], target: str, mat: ExportMaterial, model: str | None,
                   direct: bool, seed: int, samples: Samples) -> list[str]:
    """Options that pass the gate, best first, as the command-line change that gives each."""
    found: list[tuple[float, str]] = []

    def consider(label: str, make) -> None:
        try:
            cand = make()
        except BrdfdbError:
            return
        if gate_problem(cand) is None and cand.error < mat.error:
            found.append((cand.error, f"{label} (error {cand.error:.4g})"))

    if direct:
        consider("export without --direct (a refit)",
                 lambda: build(m, records, target, model=model, seed=seed, samples=samples))
    for rec in sorted(records, key=lambda r: (r.get("errors") or {}).get("l2", float("inf")))[:4]:
        if rec["model"] != mat.source_model:
            consider(f"--model {rec['model']}",
                     lambda rec=rec: build(m, [rec], target, seed=seed, samples=samples))
    diffuse = diffuse_fit(samples)
    lobe, _ = lobe_from_params(diffuse["model"], diffuse["params"], len(diffuse["params"]["kd"]))
    consider(f"a Lambertian ('brdfdb fit {m.name} --models lambert', then --model lambert)",
             lambda: finish(m, diffuse, target, lobe, [], None, samples))
    for other in ALTERNATIVE_TARGETS if not found else ():  # other targets only when this one has none
        if other != target:
            consider(f"--to {other}", lambda other=other: build(m, records, other, model=model, seed=seed,
                                                                 samples=samples))
    return [text for _, text in sorted(found)[:3]]
