"""Checks that say when a fit cannot be trusted (STYLE.md 6): bounds, mask, conditioning.

The conditioning check uses the Gauss-Newton Hessian J'J of the metric's residuals with respect
to the search coordinates, its columns scaled to unit norm (Jacobi equilibration), so that its
condition number measures how nearly parameters trade off against each other, independent of
units (a pair with correlation rho gives (1 + rho) / (1 - rho)).
"""

from __future__ import annotations

import numpy as np

from brdfdb.fit.objective import Problem
from brdfdb.safemath import FloatArray

#: Condition number of the equilibrated Hessian above which the optimum is called
#: ill-conditioned: two parameters correlated beyond 1 - 2e-8 are not separately determined.
ILL_CONDITIONED = 1e8
#: Distance to a bound, relative to the search span, that counts as "at the bound".
AT_BOUND_REL = 1e-6
#: Relative finite-difference step of the Jacobian (search coordinates).
JACOBIAN_STEP_REL = 1e-6


def bound_warnings(problem: Problem, x: FloatArray) -> list[str]:
    """One warning per parameter sitting on a bound (the optimum may lie beyond it)."""
    lay = problem.layout
    u = lay.to_search(x)
    out = []
    for i, e in enumerate(lay.entries):
        lo, hi = e.search_bounds
        # Log coordinates: a fraction of the span in decades; natural units: of the value, as
        # a colour span (0 to 1e6) says nothing about a coefficient's scale.
        scale = hi - lo if e.log else max(abs(u[i]), 1e-3 * min(hi - lo, 1.0))
        tol = AT_BOUND_REL * scale
        lo_nat, hi_nat = e.bounds
        if u[i] - lo <= tol:
            out.append(f"{e.label} at its lower bound {lo_nat:g}")
        elif hi - u[i] <= tol:
            out.append(f"{e.label} at its upper bound {hi_nat:g}")
    return out


def jacobian(problem: Problem, x: FloatArray) -> FloatArray | None:
    """d residuals / d search coordinates (M, P) by forward differences (backward at an upper bound)."""
    lay = problem.layout
    u = lay.to_search(x)
    lo, hi = lay.search_bounds()
    r0 = problem.residuals(x)
    if r0 is None:
        return None
    cols = []
    for i in range(lay.size):
        span = hi[i] - lo[i] if np.isfinite(hi[i] - lo[i]) else 1.0
        h = JACOBIAN_STEP_REL * max(abs(u[i]), span * 1e-3, 1e-12)
        if u[i] + h > hi[i]:
            h = -h
        v = u.copy()
        v[i] += h
        r = problem.residuals(lay.from_search(v))
        if r is None:
            return None
        cols.append((r - r0) / h)
    return np.stack(cols, axis=1) if cols else np.zeros((r0.size, 0))


def conditioning(problem: Problem, x: FloatArray) -> tuple[float, list[str]]:
    """(condition number of the equilibrated J'J, warnings) at x; inf if a parameter does nothing."""
    J = jacobian(problem, x)
    if J is None or J.shape[1] == 0:
        return 1.0, []
    labels = problem.layout.labels
    norms = np.linalg.norm(J, axis=0)
    dead = [labels[i] for i in np.flatnonzero(norms <= 1e-300)]
    if dead:
        return float("inf"), [f"{', '.join(dead)} do(es) not change the fit: not determined by the data"]
    Jn = J / norms
    H = Jn.T @ Jn
    sv = np.linalg.svd(H, compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf")
    if cond <= ILL_CONDITIONED:
        return cond, []
    corr = np.abs(H - np.eye(H.shape[0]))
    i, j = np.unravel_index(np.argmax(corr), corr.shape)
    return cond, [f"ill-conditioned optimum (Hessian condition number {cond:.2g}): "
                  f"{labels[i]} and {labels[j]} trade off"]


def data_warnings(problem: Problem) -> list[str]:
    """Masked entries, empty channels, and fewer data values than parameters."""
    d = problem.data
    out = []
    n_values, n_params = int(np.count_nonzero(d.w_valid > 0)), problem.layout.size
    if n_values < n_params:
        out.append(f"only {n_values} valid data values for {n_params} parameters: the parameters are "
                   "not determined by the data")
    if d.n_masked:
        out.append(f"{d.n_masked} masked (sample, channel) entries left out of the fit")
    for c, name in enumerate(d.channels):
        if not d.valid[:, c].any():
            out.append(f"channel {name} has no valid samples: its colour parameters are not determined")
    return out
