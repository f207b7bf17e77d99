"""An export session: which lobe each export starts from (mapped, by formula, or refitted), with
the refits it made kept for its own later exports.

A target that cannot express a fit as it is (a Beckmann fit for a GGX-only target, a
Cook-Torrance or Blinn-Phong fit, any non-Schlick fit for a metallic-roughness target) gets a
walter2007 lobe *refitted* to the stored samples through :func:`brdfdb.fit.fit`, never a
formula, unless ``direct`` asks for the formula (:mod:`brdfdb.export.convert`). A refit is
slow, so the session keeps each one, by (source sha256, grid, samples, model, options): a
scene, a run over several targets, or the export gate's search for better options refits a
material once. The cache lives as long as its session, never longer than the caller wants.
"""

from __future__ import annotations

import shlex
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from brdfdb.defaults import MAX_THETA_DEG
from brdfdb.errors import BrdfdbError
from brdfdb.evaluation.metrics import DEFAULT_METRIC
from brdfdb.evaluation.select import rank
from brdfdb.export.assemble import finish
from brdfdb.export.choose import choose_fit, diffuse_fit, fit_channels
from brdfdb.export.convert import lobe_direct, lobe_from_params
from brdfdb.export.facts import fact, is_anisotropic, model_of, renderer_model
from brdfdb.export.gate import gate_problem
from brdfdb.export.lobe import Lobe
from brdfdb.export.material import ExportMaterial
from brdfdb.export.samples import Samples
from brdfdb.export.targets import Target, get_target
from brdfdb.measurement import Measurement
from brdfdb.records import FitRecord

#: Targets tried as alternatives when an export fails the gate (renderers, most expressive first).
ALTERNATIVE_TARGETS = ("mitsuba", "pbrt", "gltf")
#: What an exported file states of a refit (its record's JSON keys).
REFIT_KEYS = ("model", "metric", "error", "errors", "params", "warnings")


class ExportSession:
    """Exports that share their refits (module notes)."""

    def __init__(self) -> None:
        self._refits: dict[tuple, FitRecord] = {}

    def build(self, m: Measurement, records: Sequence[FitRecord | Mapping[str, Any]], target: str,
              model: str | None = None, direct: bool = False, seed: int = 0,
              samples: Samples | None = None) -> ExportMaterial:
        """The ExportMaterial of measurement ``m`` for ``target`` from its stored fits (records in
        their JSON form are read as FitRecords here, the export's entry)."""
        declared = get_target(target)
        record = choose_fit([FitRecord.of(r) for r in records], m.name, model)
        lobe, approx, refit = self.source_lobe(m, record, declared, direct, seed)
        return finish(m, record, declared, lobe, approx, refit, samples, fit_own=not direct)

    def source_lobe(self, m: Measurement, record: FitRecord, target: Target, direct: bool,
                    seed: int = 0) -> tuple[Lobe, list[str], dict[str, Any] | None]:
        """The lobe for ``target`` from a fit: mapped, by formula (``direct``) or refitted."""
        model, params = record.model, record.params
        channels = fit_channels(record, m.name)
        mapped = lobe_from_params(model, params, channels)
        if mapped is not None and target.expresses(mapped[0]):
            return mapped[0], mapped[1], None
        if direct:
            lobe, approx = lobe_direct(model, params, channels)
            if not target.expresses(lobe):
                need = "a GGX lobe with Schlick Fresnel" if target.pbr else "a GGX lobe"
                need = need if target.anisotropic else f"an isotropic {need[2:]}"
                raise BrdfdbError(f"--direct: target {target.name} needs {need}; a formula is not a fit; "
                                  "export without --direct (refits the lobe to the samples)")
            return lobe, approx, None
        source = fact(model_of(model), "distribution")
        dist = source if source in target.distributions else target.distributions[0]
        aniso = target.anisotropic and is_anisotropic(model_of(model))
        return self.refit(m, record, dist, seed, "schlick" if target.pbr else None, anisotropic=aniso)

    def refit(self, m: Measurement, record: FitRecord, dist: str, seed: int,
              fres: str | None = None, anisotropic: bool = False) -> tuple[Lobe, list[str], dict[str, Any]]:
        """A walter2007 lobe (heitz2014 when ``anisotropic``) of ``dist`` and Fresnel ``fres``
        (default: the fit's own, a conductor's for a model without Fresnel) refitted to the stored
        samples."""
        from brdfdb.fit import FitOptions, fit

        source = record.model
        model = renderer_model(dist, fres or fact(model_of(source), "fresnel") or "conductor", anisotropic)
        opts = FitOptions(metric=DEFAULT_METRIC, uncertainty=False, seed=seed,
                          max_theta_deg=float(record.max_theta_deg or MAX_THETA_DEG))
        cache_key = (m.source.sha256, m.grid, m.n_samples, model.key, opts)
        if cache_key not in self._refits:
            self._refits[cache_key] = fit(m, model, opts).to_record()
        rec = self._refits[cache_key]
        lobe, approx = lobe_from_params(model.key, rec.params, len(rec.channels))  # type: ignore[misc]
        approx.insert(0, f"{model.key} lobe refitted to the stored samples through the fitter (seed {seed}) "
                         f"in place of the {source} fit, which this target cannot express")
        stated = rec.to_json()
        return lobe, approx, {k: stated[k] for k in REFIT_KEYS}

    def better_options(self, m: Measurement, records: Sequence[FitRecord], target: str, mat: ExportMaterial,
                       model: str | None, direct: bool, seed: int, samples: Samples) -> list[str]:
        """Options that pass the gate, best first, as the command-line change that gives each."""
        found: list[tuple[float, str]] = []

        def consider(label: str, make: Callable[[], ExportMaterial]) -> None:
            try:
                cand = make()
            except BrdfdbError:
                return
            if gate_problem(cand) is None and cand.error < mat.error:
                found.append((cand.error, f"{label} (error {cand.error:.4g})"))

        if direct:
            consider("export without --direct (a refit)",
                     lambda: self.build(m, records, target, model=model, seed=seed, samples=samples))
        for rec in rank(records)[:4]:
            if rec.model != mat.source_model:
                consider(f"--model {rec.model}",
                         lambda rec=rec: self.build(m, [rec], target, seed=seed, samples=samples))
        diffuse = diffuse_fit(samples)
        mapped = lobe_from_params(diffuse.model, diffuse.params, len(diffuse.params["kd"]))
        assert mapped is not None  # a Lambertian maps one to one
        lobe = mapped[0]
        # the two commands spelled out: 'fit' takes --models, 'export' takes --model
        consider(f"a Lambertian (run: brdfdb fit {shlex.quote(m.name)} --models lambert; then export with "
                 "--model lambert)",
                 lambda: finish(m, diffuse, get_target(target), lobe, [], None, samples))
        for other in ALTERNATIVE_TARGETS if not found else ():  # other targets only when this one has none
            if other != target:
                consider(f"--to {other}", lambda other=other: self.build(m, records, other, model=model,
                                                                         seed=seed, samples=samples))
        return [text for _, text in sorted(found)[:3]]


def build(m: Measurement, records: Sequence[FitRecord | Mapping[str, Any]], target: str,
          model: str | None = None, direct: bool = False, seed: int = 0, samples: Samples | None = None,
          session: ExportSession | None = None) -> ExportMaterial:
    """:meth:`ExportSession.build` in ``session`` (a new one by default: nothing shared)."""
    return (session or ExportSession()).build(m, records, target, model=model, direct=direct, seed=seed,
                                              samples=samples)
