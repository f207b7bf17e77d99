"""A fit's outcome, and its form in the store (a JSON record plus named arrays)."""

from __future__ import annotations

import platform
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from brdfdb.fit.warnings import FitWarning, as_warning
from brdfdb.safemath import FloatArray

#: Percentiles reported for every parameter (1 and 2 sigma of a normal distribution).
PERCENTILES = (2.5, 16.0, 50.0, 84.0, 97.5)


@dataclass
class ParamEstimate:
    """One scalar parameter: best-fit value, and the posterior summary when sampled."""

    label: str  # e.g. "kd[550nm]" or "n"
    name: str
    channel: str | None
    unit: str
    value: float
    lower: float
    upper: float
    percentiles: dict[str, float] | None = None  # "2.5", "16", "50", "84", "97.5"
    tau: float | None = None  # integrated autocorrelation time (steps)
    ess: float | None = None  # effective sample size

    def to_dict(self) -> dict[str, Any]:
        return {"label": self.label, "name": self.name, "channel": self.channel, "unit": self.unit,
                "value": self.value, "lower": self.lower, "upper": self.upper,
                "percentiles": self.percentiles, "tau": self.tau, "ess": self.ess}


@dataclass
class FitResult:
    """Everything a fit produced; :meth:`to_record` and :meth:`arrays` are what the store keeps."""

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
    #: (log and cbrt need non-negative values; :meth:`brdfdb.fit.metrics.Metric.usable`).
    n_negative: int = 0
    n_metric_masked: int = 0

    def to_record(self) -> dict[str, Any]:
        """JSON-ready record: every float finite (non-finite ones become None)."""
        rec = {
            "material": self.material, "model": self.model, "metric": self.metric,
            "optimizer": self.optimizer, "seed": self.seed, "channels": list(self.channels),
            "bands": None if self.bands is None else list(self.bands),
            "params": self.params, "estimates": [e.to_dict() for e in self.estimates],
            "error": self.error, "errors": self.errors, "wall_time_s": self.wall_time_s,
            "ns_per_sample": self.ns_per_sample, "prepare_s": self.prepare_s, "n_evals": self.n_evals,
            "n_samples": self.n_samples,
            "n_masked": self.n_masked, "n_negative": self.n_negative,
            "n_metric_masked": self.n_metric_masked, "n_angle_cut": self.n_angle_cut,
            "weighting": self.weighting,
            "max_theta_deg": self.max_theta_deg, "stages": self.stages,
            "hessian_condition": self.hessian_condition,
            "warnings": [as_warning(w).to_dict() for w in self.warnings],
            "mcmc": self.mcmc, "uncertainty_time_s": self.uncertainty_time_s, "versions": versions(),
        }
        return _finite(rec)

    def arrays(self) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {"trace": np.asarray(self.trace, dtype=np.float64)}
        if self.chain is not None:
            out["chain"] = np.asarray(self.chain, dtype=np.float32)
        return out


def _finite(obj: Any) -> Any:
    """Replace non-finite floats by None, recursively (JSON has no NaN; the store refuses it)."""
    if isinstance(obj, dict):
        return {str(k): _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _finite(obj.tolist())
    if isinstance(obj, bool | np.bool_):
        return bool(obj)
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        return float(obj) if np.isfinite(obj) else None
    return obj


def versions() -> dict[str, str]:
    """Software versions a result depends on."""
    import emcee
    import nlopt
    import scipy

    from brdfdb import __version__

    return {"brdfdb": __version__, "python": platform.python_version(), "numpy": np.__version__,
            "scipy": scipy.__version__, "nlopt": nlopt.__version__, "emcee": emcee.__version__}
