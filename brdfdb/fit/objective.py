"""The fit objective: one model, one data set, one metric; counted, traced and never NaN.

Two views of the same error (see :mod:`brdfdb.fit.metrics`):

* :meth:`Problem.projected` takes the searched (shape) parameters only and solves the linear
  colour parameters in closed form (:mod:`brdfdb.fit.projection`). For quadratic metrics this
  is the exact minimum over the linear parameters; for ``log``/``cbrt`` the linear parameters
  come from the Gauss-Newton-weighted L2 problem and the error is the exact metric at them.
* :meth:`Problem.full_error` takes every parameter (the final polish under a non-quadratic
  metric, the Hessian check).

Every call counts as one evaluation, and each improvement of the best error is recorded with
the elapsed wall time: the trace (K, 3) = (seconds, evaluations, best error).
"""

from __future__ import annotations

import time

import numpy as np

from brdfdb.fit.data import FitData
from brdfdb.fit.layout import Layout
from brdfdb.fit.metrics import Metric, metric_error
from brdfdb.fit.projection import gram_sums, quad_cost, solve_bounded
from brdfdb.models.base import Model
from brdfdb.safemath import FloatArray

#: The error reported for a parameter set whose model values are not finite: large and finite,
#: so that optimisers step away from it instead of stopping on NaN.
BAD_ERROR = 1e30


class Problem:
    """Objective of fitting ``model`` to ``data`` under ``metric``."""

    def __init__(self, model: Model, data: FitData, metric: Metric) -> None:
        self.model = model
        self.data = data
        self.metric = metric
        self.layout = Layout(model, data.channels)
        self.geom = model.prepare(data.wi, data.wo)
        self.scales = data.scales()
        cos_i = data.cos_i
        wv = data.w_valid
        self.wv_norm: FloatArray = wv / max(float(wv.sum()), 1e-300)
        self.phi_y = metric.transform(data.y, cos_i, self.scales)
        self.omega: FloatArray = self.wv_norm * metric.slope(data.y, cos_i, self.scales) ** 2
        self.x_template = self.layout.defaults()
        self.n_evals = 0
        self.best = np.inf
        self.best_x: FloatArray = self.x_template.copy()
        self.trace: list[tuple[float, int, float]] = []
        self.t0 = time.perf_counter()

    # -- model pieces -------------------------------------------------------------------------
    def bases(self, x: FloatArray) -> tuple[list[FloatArray], FloatArray] | None:
        """The linear bases and the fixed term (N, C) at parameters x; None if not finite."""
        params = self.layout.to_params(x)
        lobes = self.model.lobes(params, self.geom)
        mask = self.geom.mask[:, None]
        n, c = self.data.y.shape
        fixed = np.zeros((n, c))
        if None in lobes:
            fixed = fixed + lobes[None]
        for name, basis in lobes.items():
            if name is not None and name not in self.layout.linear:
                fixed = fixed + np.atleast_1d(np.asarray(params[name], np.float64)) * basis
        bases = [np.where(mask, lobes[name], 0.0) for name in self.layout.linear]
        fixed = np.where(mask, fixed, 0.0)
        if not (np.all(np.isfinite(fixed)) and all(np.all(np.isfinite(b)) for b in bases)):
            return None
        return bases, fixed

    def values(self, x: FloatArray) -> FloatArray | None:
        """Model values f (N, C) at full parameters x; None if not finite."""
        parts = self.bases(x)
        if parts is None:
            return None
        bases, fixed = parts
        f = fixed.copy()
        for name, basis in zip(self.layout.linear, bases, strict=True):
            f = f + x[self.layout.linear_index(name)] * basis
        return f

    # -- objectives ---------------------------------------------------------------------------
    def projected(self, x_searched: FloatArray) -> tuple[float, FloatArray]:
        """(error, full x) with the linear parameters solved for given searched ones."""
        x = self.x_template.copy()
        x[self.layout.searched] = x_searched
        parts = self.bases(x)
        if parts is None:
            return self._record(BAD_ERROR, x), x
        bases, fixed = parts
        g = gram_sums(bases, self.data.y - fixed, self.omega)
        a = solve_bounded(g, self.layout.linear_lo, self.layout.linear_hi)  # (C, K)
        for k, name in enumerate(self.layout.linear):
            x[self.layout.linear_index(name)] = a[:, k]
        if self.metric.quadratic:
            err = float(np.sqrt(np.sum(quad_cost(g, a))))
        else:
            f = fixed + sum((a[:, k] * b for k, b in enumerate(bases)), np.zeros_like(fixed))
            err = self._error_of(f)
        return self._record(err, x), x

    def full_error(self, x: FloatArray) -> float:
        """Error under the metric at full parameters x (natural units)."""
        f = self.values(x)
        return self._record(BAD_ERROR if f is None else self._error_of(f), x)

    def exact_error(self, x: FloatArray, metric: Metric | None = None) -> float:
        """Error at x from the residuals themselves (not Gram sums), not counted."""
        f = self.values(x)
        if f is None:
            return BAD_ERROR
        m = metric or self.metric
        return metric_error(m, f, self.data.y, self.data.cos_i, self.data.w_valid, self.scales)

    def all_errors(self, x: FloatArray, metrics: dict[str, Metric]) -> dict[str, float]:
        """Error under each metric at x, from one evaluation of the model (not counted)."""
        f = self.values(x)
        d = self.data
        return {name: BAD_ERROR if f is None else metric_error(m, f, d.y, d.cos_i, d.w_valid, self.scales)
                for name, m in metrics.items()}

    def residuals(self, x: FloatArray) -> FloatArray | None:
        """sqrt(w v / sum w v) (phi(f) - phi(y)), flattened over valid entries; E^2 = |r|^2."""
        f = self.values(x)
        if f is None:
            return None
        r = np.sqrt(self.wv_norm) * (self.metric.transform(f, self.data.cos_i, self.scales) - self.phi_y)
        return r[self.data.valid]

    # -- book-keeping -------------------------------------------------------------------------
    def _error_of(self, f: FloatArray) -> float:
        r = self.metric.transform(f, self.data.cos_i, self.scales) - self.phi_y
        e2 = float(np.sum(self.wv_norm * r * r))
        return float(np.sqrt(e2)) if np.isfinite(e2) else BAD_ERROR

    def _record(self, err: float, x: FloatArray) -> float:
        err = err if np.isfinite(err) else BAD_ERROR
        self.n_evals += 1
        if err < self.best:
            self.best = err
            self.best_x = x.copy()
            self.trace.append((time.perf_counter() - self.t0, self.n_evals, err))
        return err

    def trace_array(self) -> FloatArray:
        """(K, 3): elapsed seconds, evaluations, best error so far (last row: the end)."""
        rows = [*self.trace, (time.perf_counter() - self.t0, self.n_evals, self.best)]
        return np.array(rows, dtype=np.float64).reshape(-1, 3)


