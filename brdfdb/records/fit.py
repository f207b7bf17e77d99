"""A fit record: what the store keeps of one fit (JSON), typed, versioned, read back whole.

:class:`FitRecord` is the one form a fit travels in between the fitter, the store, the batch,
the command line, reports and exports (DESIGN.md, Records). :meth:`FitRecord.to_json` gives the
JSON object the store writes; :meth:`FitRecord.from_json` reads every record the store may hold:

* version 1: records written before records were typed (no ``record_version`` key; the shape
  ``FitResult.to_record`` gave then, with ``bands_option``/``noise_option`` added by the batch and
  ``selection`` by ``--select``; older ones lack the fields added since, which take their
  defaults, and hold warnings as plain sentences);
* version 2 (:data:`RECORD_VERSION`): the same fields, with the version stated.

The JSON keys are the field names, so ``brdfdb fits --json`` and the export's provenance read
as before. Keys this version does not know are kept (``extra``) and written back unchanged.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

from brdfdb.errors import BrdfdbError
from brdfdb.records.selection import Selection
from brdfdb.records.warnings import FitWarning, load_warnings

#: Version of the record written by this brdfdb (the ``record_version`` key); version 1 records
#: have no such key.
RECORD_VERSION = 2
#: JSON key of the record's version.
VERSION_KEY = "record_version"


@dataclass
class ParamEstimate:
    """One scalar parameter: best-fit value, and the posterior summary when sampled."""

    label: str  # e.g. "kd[550nm]" or "n"
    name: str
    channel: str | None
    unit: str
    value: float | None  # None once stored when it was not finite
    lower: float
    upper: float
    percentiles: dict[str, float] | None = None  # "2.5", "16", "50", "84", "97.5"
    tau: float | None = None  # integrated autocorrelation time (steps)
    ess: float | None = None  # effective sample size

    def to_dict(self) -> dict[str, Any]:
        return {"label": self.label, "name": self.name, "channel": self.channel, "unit": self.unit,
                "value": self.value, "lower": self.lower, "upper": self.upper,
                "percentiles": self.percentiles, "tau": self.tau, "ess": self.ess}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ParamEstimate:
        """From a record's entry, values as stored."""
        pct = d.get("percentiles")
        return cls(label=str(d.get("label", "?")), name=str(d.get("name", d.get("label", "?"))),
                   channel=d.get("channel"), unit=str(d.get("unit", "")), value=d.get("value"),
                   lower=_float(d.get("lower"), 0.0), upper=_float(d.get("upper"), 0.0),
                   percentiles=None if pct is None else dict(pct), tau=d.get("tau"), ess=d.get("ess"))


@dataclass
class FitRecord:
    """One stored fit. Floats that were not finite are None once stored (JSON has no NaN)."""

    model: str  # registry key "name:variant"
    metric: str
    material: str = ""
    optimizer: str = ""
    seed: int = 0
    channels: tuple[str, ...] = ()
    bands: tuple[float, ...] | None = None  # the fitted spectral bands (None: colour channels)
    params: dict[str, Any] = field(default_factory=dict)  # model-ready; per-channel ones as lists
    estimates: list[ParamEstimate] = field(default_factory=list)
    error: float | None = None  # under ``metric``
    errors: dict[str, float | None] = field(default_factory=dict)  # under every metric
    wall_time_s: float | None = None
    ns_per_sample: float | None = None
    prepare_s: float = 0.0
    n_evals: int = 0
    n_samples: int = 0
    n_masked: int = 0
    n_negative: int = 0
    n_metric_masked: int = 0
    n_angle_cut: int = 0
    weighting: str = ""
    max_theta_deg: float | None = None
    stages: list[str] = field(default_factory=list)
    hessian_condition: float | None = None
    warnings: list[FitWarning] = field(default_factory=list)
    mcmc: dict[str, Any] | None = None  # the sampler's summary (walkers, steps, tau, noise, ...)
    uncertainty_time_s: float = 0.0
    versions: dict[str, str] = field(default_factory=dict)  # software the fit ran on
    #: The batch's options, which decide whether a stored fit is of the same run (resume):
    #: ``--bands`` as given (None: colour) and ``--noise`` (None: written before the option).
    bands_option: str | None = None
    noise_option: str | None = None
    selection: Selection | None = None  # written by ``fit --select`` into each fit it compared
    extra: dict[str, Any] = field(default_factory=dict)  # keys of a newer record, kept as they are
    id: int | None = None  # the store's fit id once saved (not part of the JSON)
    version: int = RECORD_VERSION  # the version it was read as

    # -- derived ---------------------------------------------------------------------------
    @property
    def n_params(self) -> int:
        """Scalar parameters fitted (each channel of a per-channel parameter counts)."""
        return len(self.estimates)

    @property
    def n_entries(self) -> int:
        """Valid (sample, channel) entries the fit saw."""
        return self.n_samples * len(self.channels) - self.n_masked

    @property
    def selected(self) -> bool:
        """Whether ``fit --select`` kept this fit."""
        return self.selection is not None and self.selection.selected

    def error_under(self, metric: str) -> float | None:
        """The error under ``metric``: from ``errors``, else ``error`` if that is the fit's metric."""
        value = self.errors.get(metric)
        if value is None and metric == self.metric:
            value = self.error
        return None if value is None else float(value)

    @classmethod
    def of(cls, record: FitRecord | Mapping[str, Any]) -> FitRecord:
        """``record`` itself, or the record its JSON form (a mapping) describes."""
        return record if isinstance(record, FitRecord) else cls.from_json(record, record.get("id"))

    @property
    def options_hash(self) -> str:
        """The options part of the fit's natural key (:func:`options_hash`)."""
        return options_hash(self.to_json())

    def with_id(self, fit_id: int | None) -> FitRecord:
        return replace(self, id=fit_id)

    # -- JSON ------------------------------------------------------------------------------
    def to_json(self) -> dict[str, Any]:
        """The JSON object the store writes, in the key order of version 1 records, the version
        stated last. Floats are as they are: the store refuses a NaN (:meth:`FitResult.to_record
        <brdfdb.fit.result.FitResult.to_record>` writes non-finite ones as None)."""
        out: dict[str, Any] = {}
        for name in _KEY_ORDER:
            value = getattr(self, name)
            if name in _OMITTED_WHEN_NONE and value is None:
                continue
            out[name] = _json_value(name, value)
        out.update(self.extra)
        out[VERSION_KEY] = RECORD_VERSION
        return out

    @classmethod
    def from_json(cls, d: Mapping[str, Any], fit_id: int | None = None) -> FitRecord:
        """A record as the store holds it (any version up to this one's); ``id`` if given."""
        version = d.get(VERSION_KEY, 1)
        if not isinstance(version, int) or version > RECORD_VERSION:
            raise BrdfdbError(f"fit record version {version!r}: written by a newer brdfdb (this one reads "
                              f"up to {RECORD_VERSION})")
        if not isinstance(d.get("model"), str) or not isinstance(d.get("metric"), str):
            raise BrdfdbError("fit record without a model and a metric")
        known = set(_KEY_ORDER)
        values: dict[str, Any] = {k: _read(k, v) for k, v in d.items() if k in known}
        extra = {k: v for k, v in d.items() if k not in known and k not in (VERSION_KEY, "id")}
        return cls(**values, extra=extra, id=fit_id, version=version)


#: The JSON keys, in the order version 1 records have them.
_KEY_ORDER = ("material", "model", "metric", "optimizer", "seed", "channels", "bands", "params", "estimates",
              "error", "errors", "wall_time_s", "ns_per_sample", "prepare_s", "n_evals", "n_samples",
              "n_masked", "n_negative", "n_metric_masked", "n_angle_cut", "weighting", "max_theta_deg",
              "stages", "hessian_condition", "warnings", "mcmc", "uncertainty_time_s", "versions",
              "bands_option", "noise_option", "selection")
#: Fields written only when set, as version 1 records had them (``--select`` added it).
_OMITTED_WHEN_NONE = ("selection",)


#: The record fields that, with the model, metric and bands, make a fit this fit and no other:
#: the options that change its result (the search, the data it saw, the posterior's noise
#: model, whether it has one). A fit saved again under the same natural key is the same fit.
NATURAL_OPTIONS = ("optimizer", "seed", "weighting", "max_theta_deg", "bands_option", "noise_option")


def options_hash(record_json: Mapping[str, Any]) -> str:
    """sha256 of a record's :data:`NATURAL_OPTIONS` (and whether it has a posterior), from its
    JSON form, so the store and its migrations compute it from what they hold."""
    import hashlib
    import json

    picked = {k: record_json.get(k) for k in NATURAL_OPTIONS}
    picked["uncertainty"] = record_json.get("mcmc") is not None
    return hashlib.sha256(json.dumps(picked, sort_keys=True).encode()).hexdigest()


def _json_value(name: str, value: Any) -> Any:
    if name == "estimates":
        return [e.to_dict() for e in value]
    if name == "warnings":
        return [w.to_dict() for w in value]
    if name == "selection":
        return value.to_json()
    if name in ("channels", "bands") and value is not None:
        return list(value)
    return value


def _read(name: str, value: Any) -> Any:
    """One field from its JSON value; null where the field has a default takes the default."""
    if name == "estimates":
        return [ParamEstimate.from_dict(e) for e in value or []]
    if name == "warnings":
        return load_warnings(value)
    if name == "selection":
        return None if value is None else Selection.from_json(value)
    if name == "channels":
        return tuple(str(c) for c in value or ())
    if name == "bands":
        return None if not value else tuple(float(b) for b in value)
    if name in ("params", "errors", "versions"):
        return dict(value or {})
    if name == "stages":
        return list(value or [])
    if name in ("prepare_s", "uncertainty_time_s"):
        return _float(value, 0.0)
    if name in ("seed", "n_evals", "n_samples", "n_masked", "n_negative", "n_metric_masked", "n_angle_cut"):
        return 0 if value is None else int(value)
    return value


def _float(value: Any, default: float) -> float:
    return default if value is None else float(value)


def finite(obj: Any) -> Any:
    """Replace non-finite floats by None, recursively (JSON has no NaN; the store refuses it)."""
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [finite(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return finite(obj.tolist())
    if isinstance(obj, bool | np.bool_):
        return bool(obj)
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        return float(obj) if np.isfinite(obj) else None
    return obj
