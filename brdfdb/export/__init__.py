"""Export fitted materials to renderers (one module per target) and fill them into scenes.

Public API::

    from brdfdb.export import export_material, TARGETS
    mat, paths = export_material(store, "cayman", "mitsuba", "cayman.xml")

Each target module has ``realise(lobe) -> (lobe, approximations, notes)`` (what the target can
express of a lobe, exactly or with stated approximations) and ``write(material, path)``.
"""

from __future__ import annotations

import importlib
import shlex
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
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
from brdfdb.fit.select import rank
from brdfdb.records import FitRecord
from brdfdb.sanitize import display_text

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
    "library_warnings",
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


def better_options(m, records: list[FitRecord], target: str, mat: ExportMaterial, model: str | None,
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
    for rec in rank(FitRecord.of(r) for r in records)[:4]:
        if rec.model != mat.source_model:
            consider(f"--model {rec.model}",
                     lambda rec=rec: build(m, [rec], target, seed=seed, samples=samples))
    diffuse = diffuse_fit(samples)
    lobe, _ = lobe_from_params(diffuse["model"], diffuse["params"], len(diffuse["params"]["kd"]))
    # the two commands spelled out: 'fit' takes --models, 'export' takes --model
    consider(f"a Lambertian (run: brdfdb fit {shlex.quote(m.name)} --models lambert; then export with "
             "--model lambert)",
             lambda: finish(m, diffuse, target, lobe, [], None, samples))
    for other in ALTERNATIVE_TARGETS if not found else ():  # other targets only when this one has none
        if other != target:
            consider(f"--to {other}", lambda other=other: build(m, records, other, model=model, seed=seed,
                                                                 samples=samples))
    return [text for _, text in sorted(found)[:3]]


#: Longest library warning text passed on (pygltflib quotes whole data URIs).
WARNING_CHARS = 300


@contextmanager
def library_warnings() -> Iterator[list[str]]:
    """Collect the Python warnings libraries raise during an export (pygltflib, numpy) into the
    yielded list, as our own one-line messages (filled when the block ends), so that none reaches
    the user as a Python warning line with a source location."""
    messages: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            yield messages
        finally:
            for w in caught:
                text = library_warning_text(w.message, w.category, w.filename)
                if text is not None and text not in messages:
                    messages.append(text)


def library_warning_text(message: Warning | str, category: type[Warning], filename: str) -> str | None:
    """Our words for a library's warning, or None when it says nothing the user needs."""
    if issubclass(category, DeprecationWarning | PendingDeprecationWarning | ImportWarning):
        return None  # for developers (an "always" filter also surfaces the ones Python hides)
    text = display_text(" ".join(str(message).split()))
    if len(text) > WARNING_CHARS:
        text = text[:WARNING_CHARS] + "..."
    if "pygltflib" in filename:
        if "orphaned" in text:  # the input scene is never modified; its buffer data is in the output
            return None
        return f"the glTF library (pygltflib) warned: {text}; check the written file"
    if issubclass(category, RuntimeWarning):  # numpy: overflow, division by zero, invalid value
        return f"a numerical warning during the export ({text}); check the error stated in the output"
    return f"{category.__name__} during the export: {text}"
