"""A lobe made into one target's exported material: realised, refined, its kind decided and its error
measured."""

from __future__ import annotations

from typing import Any

from brdfdb.export.facts import is_anisotropic, model_of
from brdfdb.export.gltf_brdf import PbrParams
from brdfdb.export.lobe import Lobe
from brdfdb.export.material import ExportMaterial, fit_summary, provenance
from brdfdb.export.refine import fit_own as fit_own_parameters
from brdfdb.export.samples import Samples
from brdfdb.export.targets import Target
from brdfdb.measurement import Measurement
from brdfdb.records import FitRecord


def finish(m: Measurement, record: FitRecord, target: Target, lobe: Lobe, approx: list[str],
           refit: dict[str, Any] | None, samples: Samples | None = None,
           fit_own: bool = True) -> ExportMaterial:
    """Realise a lobe for a target, fit the target's own parameters where the mapping is not
    exact (``fit_own``; :mod:`brdfdb.export.refine`), decide its kind, and measure its error with
    the target's own BRDF."""
    realised, more, _ = target.realise(lobe)
    samples = samples or Samples(m, max_theta_deg=record.max_theta_deg)
    scored = [(samples.error_of(obj.eval), obj, notes) for obj, notes in target.own(realised)]
    error, obj, own_notes = min(scored, key=lambda t: t[0])
    mapping = [*more, *own_notes]  # how the lobe was mapped onto the target's parameters
    approximations = [*approx, *mapping]
    if fit_own and target.space is not None and approximations:
        obj, error, note = fit_own_parameters(target, [o for _, o, _ in scored], lobe, samples, obj, error)
        if note:  # the fitted parameters replace the mapped ones: the mapping's notes no longer apply
            approximations = [*approx, note]
    if isinstance(obj, Lobe):  # a search may leave the rotation outside [0, pi/2): the same BRDF, as written
        obj = obj.canonical()
    kind, decision = target.kind(obj)
    mat = ExportMaterial(
        name=m.name, target=target.name, lobe=obj if isinstance(obj, Lobe) else realised, kind=kind,
        decision=decision, source_model=record.model, fit=fit_summary(record), provenance=provenance(m),
        approximations=approximations, refit=refit, notes=[target.form_note(obj)], data_rms=samples.rms,
        own=obj, reference=target.reference)
    if isinstance(obj, PbrParams):
        mat.pbr = obj
    mat.notes.append(f"error evaluated with {target.reference}")
    mat.error = error
    mat.source_error = samples.source_error(record.model, record.params)
    if is_anisotropic(model_of(record.model)) and not target.anisotropic:
        mat.notes.append(anisotropy_lost(target, mat))
    return mat


def anisotropy_lost(target: Target, mat: ExportMaterial) -> str:
    """What an isotropic target loses of an anisotropic fit, in its own errors."""
    ratio = f", {mat.error / mat.source_error:.3g} times" if mat.source_error > 0 else ""
    return (f"anisotropy lost: {target.title} is isotropic, so the anisotropic {mat.source_model} fit was "
            f"refitted to one isotropic lobe; error {mat.error:.4g} against the anisotropic fit's "
            f"{mat.source_error:.4g}{ratio}")
