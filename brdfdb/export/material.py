"""The exported material: what one export of one stored fit ends as, target by target.

An :class:`ExportMaterial` holds a :class:`~brdfdb.export.lobe.Lobe` (the BRDF the target
evaluates, in our units), what the target itself evaluates (``own``: the lobe, glTF's
:class:`~brdfdb.export.gltf_brdf.PbrParams` or USD's ``PreviewSurface``), what kind of material
it is (diffuse, conductor or dielectric, decided and stated), the provenance (measurement, fit,
model, metric), every approximation made on the way, and the error of the exported material
against the measurement under the default metric (Ngan et al. 2005 cosine-weighted L2,
:mod:`brdfdb.evaluation.metrics`), next to the source fit's own error on the same samples, so a user
can see what the conversion cost.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from brdfdb.evaluation.metrics import DEFAULT_METRIC
from brdfdb.export.choose import is_solved
from brdfdb.export.gltf_brdf import PbrParams
from brdfdb.export.lobe import Lobe
from brdfdb.measurement import Measurement
from brdfdb.records import FitRecord

#: What an exported file states of the fit it came from (its record's JSON keys, in this order).
SUMMARY_KEYS = ("id", "model", "metric", "error", "errors", "params", "estimates", "channels", "warnings",
                "max_theta_deg", "n_samples", "optimizer", "seed", "mcmc")
#: What it states of the Lambertian the exporter solved itself: no stored fit behind it.
SOLVED_KEYS = ("model", "metric", "params", "max_theta_deg")


@dataclass
class ExportMaterial:
    """One exported material: the lobe a target evaluates, its kind, provenance and cost."""

    name: str  # measurement name
    target: str
    lobe: Lobe
    kind: str  # "diffuse" | "conductor" | "dielectric"
    decision: str  # one sentence: why this kind
    source_model: str  # the source fit's model key
    fit: dict[str, Any]  # what the file states of the source fit (:func:`fit_summary`)
    provenance: dict[str, Any]  # measurement: name, file, format, sha256, description, channels
    approximations: list[str] = field(default_factory=list)
    refit: dict[str, Any] | None = None  # the refit's record when a GGX lobe was refitted
    metric: str = DEFAULT_METRIC
    error: float = float("nan")  # exported material vs measurement, under ``metric``
    source_error: float = float("nan")  # the source fit vs the same samples, same metric
    data_rms: float = float("nan")  # weighted RMS of f cos(theta_i) of the data: scale of ``error``
    pbr: PbrParams | None = None  # metallic-roughness parameters (glTF, MaterialX)
    notes: list[str] = field(default_factory=list)  # target-specific statements (form written)
    own: Any = None  # what the target evaluates: a Lobe, PbrParams or usd.PreviewSurface
    reference: str = ""  # the BRDF the error was evaluated with
    warnings: list[str] = field(default_factory=list)  # export-gate problems written anyway (--force)

    @property
    def form(self) -> str:
        return self.lobe.form

    def summary_lines(self) -> list[str]:
        """Plain lines every target writes as a comment or metadata."""
        lines = [
            f"brdfdb export of material {self.name!r} (source {self.provenance.get('file_name', '?')}, "
            f"sha256 {self.provenance.get('sha256', '')[:16]})",
            f"fit: {self.source_model} under metric {self.fit.get('metric', '?')}; kind: {self.kind} "
            f"({self.decision}); form: {self.form}",
            f"error under {self.metric} (Ngan 2005 cosine-weighted L2, sr^-1): exported {self.error:.6g}, "
            f"source fit {self.source_error:.6g}, data RMS {self.data_rms:.6g}",
        ]
        lines += [f"approximation: {a}" for a in self.approximations] or ["approximation: none"]
        lines += [f"note: {n}" for n in self.notes]
        return lines

    def to_dict(self) -> dict[str, Any]:
        """Everything, JSON-ready (the JSON target and the other targets' metadata)."""
        from dataclasses import asdict

        out = {k: v for k, v in asdict(self).items() if k not in ("lobe", "pbr", "own")}
        out["lobe"] = asdict(self.lobe) | {"form": self.form, "model": self.lobe.model_key(),
                                           "model_params": self.lobe.model_params()}
        out["pbr"] = None if self.pbr is None else asdict(self.pbr)
        out["own"] = None if self.own is None or isinstance(self.own, Lobe) else \
            {"type": type(self.own).__name__, **asdict(self.own)}
        return out


def fit_summary(record: FitRecord) -> dict[str, Any]:
    """The source fit as an exported file states it: its JSON record's :data:`SUMMARY_KEYS` with
    its store id, or for the exporter's own Lambertian only :data:`SOLVED_KEYS`."""
    stated = {"id": record.id, **record.to_json()}
    return {k: stated[k] for k in (SOLVED_KEYS if is_solved(record) else SUMMARY_KEYS)}


def provenance(m: Measurement) -> dict[str, Any]:
    return {"name": m.name, "file_name": m.source.file_name, "format": m.source.format,
            "sha256": m.source.sha256, "description": m.description, "grid": m.grid,
            "channels": m.channels.describe(), "sample_name": m.metadata.get("SAMPLE_NAME", "")}
