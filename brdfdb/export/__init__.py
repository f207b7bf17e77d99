"""Export fitted materials to renderers (one module per target) and fill them into scenes.

Public API::

    from brdfdb.export import export_material, all_targets
    mat, paths = export_material(store, "cayman", "mitsuba", "cayman.xml")

Each target module declares itself (``TARGET``, a :class:`~brdfdb.export.targets.Target`: name,
suffixes, distributions, whether it is a PBR target, realise, write, optional scene filling);
:mod:`brdfdb.export.targets` is the registry. Several exports that should share their refits
pass one :class:`~brdfdb.export.session.ExportSession`.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from brdfdb.export.choose import choose_fit
from brdfdb.export.gate import GATE_FACTOR, GATE_FLOOR, ExportGateError, gate_problem
from brdfdb.export.gltf_brdf import PbrParams
from brdfdb.export.lobe import Lobe
from brdfdb.export.material import ExportMaterial
from brdfdb.export.samples import Samples
from brdfdb.export.session import ExportSession, build
from brdfdb.export.targets import TARGETS, Target, all_targets, get_target
from brdfdb.sanitize import display_text

__all__ = [
    "GATE_FACTOR",
    "GATE_FLOOR",
    "TARGETS",
    "ExportGateError",
    "ExportMaterial",
    "ExportSession",
    "Lobe",
    "PbrParams",
    "Samples",
    "Target",
    "all_targets",
    "build",
    "export_material",
    "get_target",
    "library_warnings",
]


def export_material(store, name: str, target: str, path: str | Path, model: str | None = None,
                    direct: bool = False, seed: int = 0, force: bool = False,
                    session: ExportSession | None = None) -> tuple[ExportMaterial, list[Path]]:
    """Export the stored fit of ``name`` to ``target`` at ``path``; returns the material and files written.

    The export gate: a material that fails :func:`~brdfdb.export.gate.gate_problem` is not
    written (:class:`ExportGateError`, naming the better options found) unless ``force``, which
    writes it with the problem stated in the file and in ``mat.warnings``. ``session`` shares
    refits with the caller's other exports (a new one by default).
    """
    declared = get_target(target)
    session = session or ExportSession()
    check_output(path)  # a planted link or a missing folder is refused before a (slow) refit
    m, records = store.load(name), store.fits(name)
    samples = Samples(m, max_theta_deg=choose_fit(records, name, model).max_theta_deg)  # the fit's cut
    mat = session.build(m, records, target, model=model, direct=direct, seed=seed, samples=samples)
    problem = gate_problem(mat)
    if problem is not None:
        how = " (--direct)" if direct else ""
        what = f"the {target} export of {name!r} from its {mat.source_model} fit{how}"
        if not force:
            better = session.better_options(m, records, target, mat, model, direct, seed, samples)
            hint = f"; better: {'; '.join(better)}" if better else \
                "; no better option found among the stored fits"
            raise ExportGateError(f"{what}: {problem}{hint}; nothing written (--force writes it anyway)")
        mat.warnings.append(f"{what}: {problem}; written because of --force (without it the export is "
                            "refused and better options are named)")
        mat.notes.append(f"WARNING (written with --force): {problem}")
    return mat, declared.write(mat, Path(path))


def check_output(path: str | Path) -> None:
    """Refuse an output file that is a link, a folder, or in a missing folder (brdfdb.safeio)."""
    from brdfdb.safeio import for_file

    root = for_file(path)
    root.check(root.path / Path(path).name)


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
