"""Errors of exported materials against the measurement, under one metric, at the fitter's samples.

The default metric is Ngan et al. 2005's cosine-weighted L2 (:mod:`brdfdb.evaluation.metrics`); the
samples are the fitter's (its angle cut and weights), so an exported material's error and the
source fit's are comparable.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from brdfdb.errors import BrdfdbError
from brdfdb.evaluation.data import FitData, prepare_data
from brdfdb.evaluation.metrics import DEFAULT_METRIC, get_metric, metric_error
from brdfdb.measurement import Measurement
from brdfdb.models import get_model
from brdfdb.safemath import FloatArray


class Samples:
    """The measurement's samples as the fitter sees them, for errors under one metric."""

    def __init__(self, m: Measurement, bands: str | None = None, max_theta_deg: float | None = None,
                 metric: str = DEFAULT_METRIC) -> None:
        kwargs = {} if max_theta_deg is None else {"max_theta_deg": max_theta_deg}
        self.data: FitData = prepare_data(m, bands, **kwargs)
        self.metric = get_metric(metric)
        self.scales = self.data.scales()

    @property
    def rms(self) -> float:
        return self.scales.rms_fc

    def error(self, f: FloatArray) -> float:
        d = self.data
        if f.shape[1] != d.y.shape[1]:
            raise BrdfdbError(f"{d.name}: exported material has {f.shape[1]} channels, data {d.y.shape[1]}")
        return metric_error(self.metric, f, d.y, d.cos_i, d.w_valid, self.scales)

    def error_of(self, evaluate: Any) -> float:
        """Error of any evaluator ``(wi, wo) -> (N, C)``."""
        return self.error(evaluate(self.data.wi, self.data.wo))

    def subset(self, rows: np.ndarray) -> Samples:
        """The same metric and scales on a subset of the samples (for a search)."""
        out = Samples.__new__(Samples)
        out.data, out.metric, out.scales = self.data.take(rows), self.metric, self.scales
        return out

    def residuals_of(self, obj: Any) -> FloatArray:
        """Residuals r whose sum of squares is the squared error of ``obj`` (for least squares)."""
        d = self.data
        f = obj.eval_data(d) if hasattr(obj, "eval_data") else obj.eval(d.wi, d.wo)
        r = self.metric.transform(f, d.cos_i, self.scales) - self.metric.transform(d.y, d.cos_i, self.scales)
        wv = d.w_valid
        out = np.sqrt(wv / max(float(np.sum(wv)), 1e-300)) * r
        return np.where(np.isfinite(out), out, 1e3).reshape(-1)

    def error_of_obj(self, obj: Any) -> float:
        """Error of a material object with ``eval(wi, wo)``."""
        return self.error_of(obj.eval)

    def source_error(self, model: str, params: dict[str, Any]) -> float:
        """Error of the stored fit itself, through the model registry."""
        return self.error(get_model(model).eval(params, self.data.wi, self.data.wo))
