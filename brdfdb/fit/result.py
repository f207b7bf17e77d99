"""A fit's outcome, and its form in the store (a :class:`~brdfdb.records.FitRecord` plus named arrays)."""

from __future__ import annotations

import platform
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from brdfdb.records.fit import FitRecord, ParamEstimate, finite
from brdfdb.records.warnings import FitWarning, as_warning
from brdfdb.safemath import FloatArray

__all__ = ["PERCENTILES", "FitResult", "ParamEstimate", "versions"]

#: Percentiles reported for every parameter (1 and 2 sigma of a normal distribution).
PERCENTILES = (2.5, 16.0, 50.0, 84.0, 97.5)


@dataclass
class FitResult:
    """Everything a fit produced; :meth:`to_record` and :meth:`arrays` are what the store keeps,
    :meth:`from_record` their inverse."""

    material: str
    model: str  # "name:variant"
    metric: str
    optimizer: str
    seed: int
    channels: tuple[str, ...]
    bands: tuple[float, ...] | None
    params: dict[str, float | list[float]]  # model-ready: per-channel parameters as lists
    estimates: list[ParamEstimate]
    error: float
    errors: dict[str, float]
    wall_time_s: float
    n_evals: int
    n_samples: int
    n_masked: int
    n_angle_cut: int
    weighting: str
    max_theta_deg: float
    stages: list[str]
    hessian_condition: float
    warnings: list[FitWarning] = field(default_factory=list)  # stored as dicts (FitWarning.to_dict)
    trace: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    mcmc: dict[str, Any] | None = None  # summary: walkers, steps, acceptance, tau, ess, converged
    chain: np.ndarray | None = None  # (steps, walkers, P + 1) float32, after burn-in
    uncertainty_time_s: float = 0.0
    #: The model's evaluation cost in ns per direction pair, all fitted channels
    #: (:func:`brdfdb.fit.fitter.eval_ns_per_sample`).
    ns_per_sample: float = float("nan")
    prepare_s: float = 0.0  # preparing the data (angle cut, weights, colour conversion), not fit time
    #: Valid entries below 0 (kept as the file has them), and those the fit's metric left out
    #: (log and cbrt need non-negative values; :meth:`brdfdb.evaluation.metrics.Metric.usable`).
    n_negative: int = 0
    n_metric_masked: int = 0
    #: The options the fit ran with that tell one batch run from another (FitOptions.bands, .noise).
    bands_option: str | None = None
    noise_option: str | None = None

    def to_record(self) -> FitRecord:
        """The record the store keeps (with :meth:`arrays`): every float finite, non-finite ones
        None (JSON has no NaN; the store refuses it), numpy values as plain Python ones."""
        same = {name: getattr(self, name) for name in _SHARED}
        record = FitRecord(**same, channels=tuple(self.channels),
                           bands=None if self.bands is None else tuple(self.bands),
                           estimates=list(self.estimates), errors=dict(self.errors), stages=list(self.stages),
                           warnings=[as_warning(w) for w in self.warnings], versions=versions())
        return FitRecord.from_json(finite(record.to_json()))

    @classmethod
    def from_record(cls, record: FitRecord, arrays: dict[str, np.ndarray] | None = None) -> FitResult:
        """The result a stored record (and its arrays, :meth:`arrays`' form) came from; a float
        stored as null (it was not finite) reads NaN."""
        arrays = arrays or {}
        same = {name: getattr(record, name) for name in _SHARED}
        same.update({name: _nan(same[name]) for name in _NULLABLE})
        return cls(**same, channels=tuple(record.channels), bands=record.bands,
                   estimates=list(record.estimates), errors={k: _nan(v) for k, v in record.errors.items()},
                   stages=list(record.stages), warnings=list(record.warnings),
                   trace=np.asarray(arrays.get("trace", np.zeros((0, 3))), dtype=np.float64),
                   chain=arrays.get("chain"))

    def arrays(self) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {"trace": np.asarray(self.trace, dtype=np.float64)}
        if self.chain is not None:
            out["chain"] = np.asarray(self.chain, dtype=np.float32)
        return out


#: Fields a FitResult and its FitRecord hold alike.
_SHARED = ("material", "model", "metric", "optimizer", "seed", "params", "error", "wall_time_s", "n_evals",
           "n_samples", "n_masked", "n_angle_cut", "weighting", "max_theta_deg", "hessian_condition", "mcmc",
           "uncertainty_time_s", "ns_per_sample", "prepare_s", "n_negative", "n_metric_masked",
           "bands_option", "noise_option")
#: Floats of a record that are None when they were not finite.
_NULLABLE = ("error", "wall_time_s", "max_theta_deg", "hessian_condition", "ns_per_sample")


def _nan(value: float | None) -> float:
    return float("nan") if value is None else float(value)


def versions() -> dict[str, str]:
    """Software versions a result depends on."""
    import emcee
    import nlopt
    import scipy

    from brdfdb import __version__

    return {"brdfdb": __version__, "python": platform.python_version(), "numpy": np.__version__,
            "scipy": scipy.__version__, "nlopt": nlopt.__version__, "emcee": emcee.__version__}
