"""The fit objective: one model, one data set, one metric; counted, traced and never NaN.

Two views of the same error (see :mod:`brdfdb.evaluation.metrics`):

* :meth:`Problem.projected` takes the searched (shape) parameters only and solves the linear
  colour parameters in closed form (:mod:`brdfdb.fit.projection`). For quadratic metrics this
  is the exact minimum over the linear parameters; for ``log``/``cbrt`` the linear parameters
  come from the Gauss-Newton-weighted L2 problem and the error is the exact metric at them.
* :meth:`Problem.full_error` takes every parameter (the final polish under a non-quadratic
  metric, the Hessian check).

Every call counts as one evaluation, and each improvement of the best error is recorded with
the elapsed wall time: the trace (K, 3) = (seconds, evaluations, best error).

For a quadratic metric and a model that offers a :class:`~brdfdb.models.base.LinearForm`, the
Gram sums come from sums grouped once over the distinct values of the form's per-pair quantity
(:class:`GroupedSums`): a trial of the shape parameters then costs O(U K^2) for U distinct values
(720 for Blinn-Phong's N.H, about 31,000 for Cook-Torrance's tan^2 theta_h on the MERL grid)
instead of O(N C K^2), with the same sums. A reparameterising form (Cook-Torrance with Schlick
Fresnel: (kd, ks F0, ks (1 - F0))) also removes parameters from the search (``searched``).
"""

from __future__ import annotations

import time

import numpy as np

from brdfdb.evaluation.data import FitData
from brdfdb.evaluation.metrics import Metric, metric_error
from brdfdb.fit.layout import Layout
from brdfdb.fit.projection import GramSums, gram_sums, quad_cost, solve_constrained
from brdfdb.models.base import LinearForm, Model
from brdfdb.safemath import FloatArray

#: Shapes below this are taken as 0 in the grouped Gram sums: their products would otherwise be
#: subnormal numbers, which x86 CPUs multiply about 100 times slower (a sharp lobe's tail
#: underflows there); the change to any sum is below 1e-100 relative.
TINY_SHAPE = 1e-100

#: The error reported for a parameter set whose model values are not finite: large and finite,
#: so that optimisers step away from it instead of stopping on NaN.
BAD_ERROR = 1e30


class Problem:
    """Objective of fitting ``model`` to ``data`` under ``metric``."""

    def __init__(self, model: Model, data: FitData, metric: Metric, use_form: bool = True) -> None:
        self.model = model
        self.data = data
        self.metric = metric
        self.layout = Layout(model, data.channels)
        self.geom = data.geometry(model)
        self.scales = data.scales()
        self.wv_norm, self.phi_y, self.omega = data.metric_arrays(metric)
        self.form: LinearForm | None = model.linear_form(self.geom) if use_form and metric.quadratic else None
        lay = self.layout
        if self.form is None:
            self.coef_names, self.coef_lo, self.coef_hi = lay.linear, lay.linear_lo, lay.linear_hi
            self.coef_rows: tuple[tuple[float, ...], ...] = ()
            self.coef_limits: tuple[float, ...] = ()
            replaced = set(lay.linear)
        else:
            f = self.form
            self.coef_names, self.coef_lo, self.coef_hi = list(f.names), f.lower, f.upper
            self.coef_rows, self.coef_limits = f.rows, f.limits
            replaced = set(f.replaces)
            self.grouped = GroupedSums.of(f, data.y, self.omega)
        #: Entries the shape search moves (the Gram sums depend on these only).
        self.searched = [i for i, e in enumerate(lay.entries) if e.param.name not in replaced]
        self.replaced = [p.name for p in model.params if p.name in replaced]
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
        """Model values f (N, C) at full parameters x; None if not finite.

        With a LinearForm, f_c = sum_k a_ck s_k(q) h_k from the form (the same values,
        ``tests/fit/test_linear_form.py``), which needs no per-pair work beyond K gathers (the
        model's own evaluation may sort its Fresnel arguments first); else the model's eval.
        """
        if self.form is not None:
            return self._form_values(x)
        with np.errstate(over="ignore", invalid="ignore"):  # the model's own (fast) evaluation
            f = self.model.eval_prepared(self.layout.to_params(x), self.geom)
        return f if np.all(np.isfinite(f)) else None

    def _form_values(self, x: FloatArray) -> FloatArray | None:
        form = self.form
        assert form is not None
        a = self.coefficients(x[None])[0]  # (C, K)
        shapes = form.shapes(self.layout.to_params(x), form.q)
        n = self.data.n
        cols = np.empty((n, len(shapes)))
        for k, s in enumerate(shapes):
            s = np.asarray(s, dtype=np.float64)
            if s.ndim == 0:
                np.multiply(form.h[:, k], s, out=cols[:, k])
            else:
                s = np.where(np.abs(s) < TINY_SHAPE, 0.0, s)  # as in the grouped sums
                np.multiply(form.h[:, k], s if form.inverse is None else s[form.inverse], out=cols[:, k])
        f = cols @ a.T
        return f if np.all(np.isfinite(f)) else None

    def gram(self, x: FloatArray) -> GramSums | None:
        """Gram sums of the coefficients at parameters x (only ``searched`` entries matter)."""
        if self.form is not None:
            return self.grouped.gram(self.form.shapes(self.layout.to_params(x), self.form.q))
        parts = self.bases(x)
        if parts is None:
            return None
        bases, fixed = parts
        return gram_sums(bases, self.data.y - fixed, self.omega)

    def coefficients(self, xs: FloatArray) -> FloatArray:
        """Linear coefficients (W, C, K) of parameter vectors xs (W, P)."""
        values = {n: xs[:, self.layout.linear_index(n)] for n in self.replaced}
        if self.form is not None:
            return self.form.coefficients(values)
        k = len(self.coef_names)
        return np.stack([values[n] for n in self.coef_names], axis=-1) if k else np.zeros((xs.shape[0], 0, 0))

    def set_coefficients(self, x: FloatArray, a: FloatArray) -> None:
        """Write coefficients a (C, K) into x as model parameters."""
        values = self.form.to_params(a) if self.form is not None else {
            n: a[:, k] for k, n in enumerate(self.coef_names)}
        for name, v in values.items():
            x[self.layout.linear_index(name)] = v

    # -- objectives ---------------------------------------------------------------------------
    def projected(self, x_searched: FloatArray) -> tuple[float, FloatArray]:
        """(error, full x) with the linear parameters solved for given searched ones."""
        x = self.x_template.copy()
        x[self.searched] = x_searched
        if self.form is not None:
            g = self.gram(x)
            if g is None or not (np.all(np.isfinite(g.G)) and np.all(np.isfinite(g.b))):
                return self._record(BAD_ERROR, x), x
            a = solve_constrained(g, self.coef_lo, self.coef_hi, self.coef_rows, self.coef_limits)
            self.set_coefficients(x, a)
            return self._record(float(np.sqrt(np.sum(quad_cost(g, a)))), x), x
        parts = self.bases(x)
        if parts is None:
            return self._record(BAD_ERROR, x), x
        bases, fixed = parts
        g = gram_sums(bases, self.data.y - fixed, self.omega)
        a = solve_constrained(g, self.coef_lo, self.coef_hi)  # (C, K)
        self.set_coefficients(x, a)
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
        """Error under each metric at x, from one evaluation of the model (not counted).

        f and f cos(theta_i) are formed once and every residual is squared in place: this runs
        on every sample once per fit, for each of the four metrics.
        """
        f = self.values(x)
        if f is None:
            return dict.fromkeys(metrics, BAD_ERROR)
        fc = f * self.data.cos_i[:, None]
        r = np.empty_like(f)  # one scratch array for every metric's residuals
        out = {}
        for name, m in metrics.items():
            m.transform_into(f, fc, self.scales, out=r)
            r -= self.data.phi_y(m)
            np.multiply(r, r, out=r)
            e2 = float(np.vdot(self.data.wv_norm_of(m), r))  # each metric's own usable entries
            out[name] = float(np.sqrt(e2)) if np.isfinite(e2) else BAD_ERROR
        return out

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




class GroupedSums:
    """Weighted sums of a LinearForm's parameter-free factors, grouped by distinct value of q.

    H[c, p, u] = sum_{n in u} omega_nc h_k h_l (pair p = (k, l), k <= l), Y[c, k, u] =
    sum_{n in u} omega_nc h_k y_nc, yy[c] = sum_n omega_nc y_nc^2; then for shapes s_k (U,)
    G_ckl = sum_u s_k s_l H[c, p(k,l), u] and b_ck = sum_u s_k Y[c, k, u]: exactly the Gram sums
    of the bases s_k(q_n) h_nk, grouped once per data set instead of summed over N per trial.
    Channels with the same omega column (the usual case) share one H. Constant shapes (scalars)
    use the precomputed totals.
    """

    def __init__(self, H: FloatArray, Y: FloatArray, yy: FloatArray, pairs: list[tuple[int, int]]) -> None:
        self.H, self.Y, self.yy, self.pairs = H, Y, yy, pairs
        self.H_total, self.Y_total = H.sum(axis=2), Y.sum(axis=2)

    @classmethod
    def of(cls, form: LinearForm, y: FloatArray, omega: FloatArray) -> GroupedSums:
        c = y.shape[1]
        k = form.h.shape[1]
        u = form.q.size
        inv = form.inverse
        pairs = [(i, j) for i in range(k) for j in range(i, k)]
        cols = 1 if bool(np.all(omega == omega[:, :1])) else c

        def group(v: FloatArray) -> FloatArray:
            return v if inv is None else np.bincount(inv, weights=v, minlength=u)

        H = np.empty((cols, len(pairs), u))
        for ci in range(cols):
            w = omega[:, ci]
            for p, (i, j) in enumerate(pairs):
                H[ci, p] = group(w * form.h[:, i] * form.h[:, j])
        Y = np.empty((c, k, u))
        for ci in range(c):
            wy = omega[:, ci] * y[:, ci]
            for i in range(k):
                Y[ci, i] = group(wy * form.h[:, i])
        yy = np.einsum("nc,nc,nc->c", omega, y, y)
        return cls(H, Y, yy, pairs)

    def gram(self, shapes: tuple[FloatArray | float, ...]) -> GramSums | None:
        """Gram sums for the shapes (each (U,) or a constant); None if not finite."""
        # A shape given twice (Schlick's two coefficients share one lobe) is cleaned, and its
        # products formed, once.
        same = [next(j for j in range(k + 1) if shapes[j] is v) for k, v in enumerate(shapes)]
        cleaned: dict[int, FloatArray] = {}
        for k in sorted(set(same)):
            v = np.asarray(shapes[k], dtype=np.float64)
            if not np.all(np.isfinite(v)):
                return None
            cleaned[k] = v if v.ndim == 0 else np.where(np.abs(v) < TINY_SHAPE, 0.0, v)
        s = [cleaned[j] for j in same]
        c, k = self.Y.shape[0], len(s)
        G = np.empty((self.H.shape[0], k, k))
        products: dict[tuple[int, int], FloatArray] = {}
        for p, (i, j) in enumerate(self.pairs):
            si, sj = s[i], s[j]
            if si.ndim == 0 and sj.ndim == 0:
                val = si * sj * self.H_total[:, p]
            else:
                key = (same[i], same[j])
                if key not in products:
                    products[key] = si * sj
                val = self.H[:, p] @ products[key]
            G[:, i, j] = G[:, j, i] = val
        b = np.empty((c, k))
        for i, si in enumerate(s):
            b[:, i] = si * self.Y_total[:, i] if si.ndim == 0 else self.Y[:, i] @ si
        return GramSums(np.broadcast_to(G, (c, k, k)).copy(), b, self.yy.copy())
