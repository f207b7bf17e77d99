"""Conductor Fresnel fits: scan each channel's Fresnel curve, polish per channel, then jointly.

Why. A microfacet conductor is f_c = kd_c / pi + ks_c F(cos theta_d; eta_c, kappa_c) S(m), so
with ks projected out the data sees the *shape* of the Fresnel curve, and for a metal that shape
depends on eta and kappa almost only through F0 to first order in 1/|n| (1 - F ~
(1 - F0)(c + 1/c) / 2, the good-conductor limit of Born & Wolf Sec. 14.2); the second
parameter enters at order 1/|n|^2. On noise-free Mitsuba ``roughconductor`` data the objective
in (eta, kappa) is a plateau (a flat F with ks < 1, toward kappa = 20) with a narrow well at
the truth, and the joint search of m and 2 C Fresnel parameters missed it in all 9 sets of
``tests/fit/test_conductor_recovery.py`` (errors 14-130,000 times the error at the truth).

What. Given m (and any other shape parameter), the channels separate: each channel's error is a
function of its own (eta, kappa), with (kd, ks) solved in closed form, and its weighted sums can
be grouped once over the distinct cos(theta_d) values (F depends on nothing else), so a trial
costs O(U) for U distinct values instead of O(N C). From the searched optimum:

1. scan a grid in the Fresnel curve's own coordinates, F0 and the position t along the arc of
   indices with that F0 inside the bounds (:func:`brdfdb.models.fresnel.index_from_arc`), all
   candidates and channels at once, on at most ``SCAN_BINS`` grouped values;
2. polish each channel with BOBYQA in (F0, t) on its exact grouped error, from the searched
   point and the best distinct scan points;
3. polish every searched parameter jointly by bounded least squares on the residuals, Fresnel in
   (F0, t), (kd, ks) projected at each trial; keep the result only if it beats the searched one.

For microfacet models whose only linear parameters are kd and ks, with per-channel eta and kappa.
Under a quadratic metric the grouped sums are the projected objective exactly; under ``log`` or
``cbrt`` they are its Gauss-Newton-weighted proxy (the weights the projection uses), which is
enough to find the basin: step 3 and the final comparison use the problem's own error.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import dataclass

import nlopt
import numpy as np
from scipy.optimize import least_squares

from brdfdb.fit.objective import BAD_ERROR, Problem
from brdfdb.fit.projection import GramSums, quad_cost, solve_bounded
from brdfdb.models.fresnel import arc_f0_max, arc_from_index, fresnel_conductor, index_from_arc
from brdfdb.models.microfacet import MicrofacetModel
from brdfdb.safemath import FloatArray

#: Grid of the scan: F0 values (denser towards 1, where metals are) and arc positions t.
SCAN_F0 = np.concatenate([np.linspace(0.0, 0.9, 19)[:-1], 1.0 - np.geomspace(0.1, 2e-4, 14)])
SCAN_T = np.linspace(0.0, 1.0, 26)
#: Grouped cos(theta_d) values the scan uses at most (binned in theta_d above that); the polish
#: always uses every distinct value.
SCAN_BINS = 2048
#: Distinct scan candidates polished per channel, their minimum separation in the unit (F0, t)
#: box, and the BOBYQA budget of each polish.
POLISH_STARTS = 3
START_SEPARATION = 0.08
POLISH_EVALS = 300
#: Iterations of the joint least-squares polish at most (each costs 1 + dimensions evaluations:
#: its Jacobian is by forward differences).
JOINT_ITERATIONS = 30
#: Residual standing in for a model value that is not finite (large, so the step is refused).
NOT_FINITE_RESIDUAL = 1e15


@dataclass(frozen=True)
class _Sums:
    """Per-channel weighted sums, grouped over U values q of cos(theta_d): the 2 x 2 Gram matrix of
    (kd basis, F S) and the data for any F(q). kd's column is h0 = mask / pi."""

    q: FloatArray  # (U,)
    h00: FloatArray  # (C,)   sum w h0^2
    h0s: FloatArray  # (C, U) sum w h0 S
    hss: FloatArray  # (C, U) sum w S^2
    y0: FloatArray  # (C,)   sum w h0 y
    ys: FloatArray  # (C, U) sum w S y
    yy: FloatArray  # (C,)

    def binned(self, bins: int) -> _Sums:
        """The same sums on at most ``bins`` values (equal steps of theta_d), for the scan only."""
        if self.q.size <= bins:
            return self
        theta = np.arccos(np.clip(self.q, 0.0, 1.0))
        idx = np.minimum((theta / (0.5 * np.pi) * bins).astype(np.intp), bins - 1)
        used, inv = np.unique(idx, return_inverse=True)

        def group(v: FloatArray) -> FloatArray:
            return np.stack([np.bincount(inv, weights=row, minlength=used.size) for row in v])

        count = np.bincount(inv, minlength=used.size)
        q = np.bincount(inv, weights=self.q, minlength=used.size) / count
        return _Sums(q, self.h00, group(self.h0s), group(self.hss), self.y0, group(self.ys), self.yy)


class _Conductor:
    """The projected objective of one fit, split by channel at fixed shape parameters."""

    def __init__(self, problem: Problem) -> None:
        self.problem = problem
        lay = problem.layout
        self.model = problem.model
        self.pairs = lay.channel_pairs("eta", "kappa")
        self.eta_lo, self.eta_hi = lay.entries[self.pairs[0][0]].bounds
        self.kappa_hi = lay.entries[self.pairs[0][1]].bounds[1]
        self.order = [problem.coef_names.index(n) for n in ("kd", "ks")]
        fresnel = {i for pair in self.pairs for i in pair}
        self.shape_idx = [i for i in problem.searched if i not in fresnel]

    def sums(self, x: FloatArray) -> _Sums:
        p = self.problem
        geom = self.model._geom(p.geom)
        s = self.model.specular(p.layout.to_params(x), geom)  # (N,), 0 where masked
        h0 = geom.diffuse_basis[:, 0]
        lut = self.model.fresnel_lut(geom)
        w, y = p.omega, p.data.y

        def group(v: FloatArray) -> FloatArray:
            inv = lut.inverse
            return v if inv is None else np.bincount(inv, weights=v, minlength=lut.values.size)

        ws, wy = w * s[:, None], w * y
        return _Sums(
            q=lut.values, h00=np.einsum("nc,n->c", w, h0 * h0),
            h0s=np.stack([group(ws[:, c] * h0) for c in range(w.shape[1])]),
            hss=np.stack([group(ws[:, c] * s) for c in range(w.shape[1])]),
            y0=wy.T @ h0, ys=np.stack([group(wy[:, c] * s) for c in range(w.shape[1])]),
            yy=np.einsum("nc,nc->c", wy, y))

    def costs(self, sums: _Sums, eta: FloatArray, kappa: FloatArray, channels: list[int]) -> FloatArray:
        """Squared error (len(channels), J) of each listed channel at each candidate (eta, kappa),
        (kd, ks) solved within their bounds; F is evaluated once for all channels."""
        f = fresnel_conductor(sums.q[None, :], eta[:, None], kappa[:, None])  # (J, U)
        ff = f * f
        k_d, k_s = self.order
        j = eta.size
        out = np.empty((len(channels), j))
        for row, c in enumerate(channels):
            G = np.empty((j, 2, 2))
            G[:, k_d, k_d] = sums.h00[c]
            G[:, k_d, k_s] = G[:, k_s, k_d] = f @ sums.h0s[c]
            G[:, k_s, k_s] = ff @ sums.hss[c]
            b = np.empty((j, 2))
            b[:, k_d] = sums.y0[c]
            b[:, k_s] = f @ sums.ys[c]
            g = GramSums(G, b, np.full(j, sums.yy[c]))
            with np.errstate(all="ignore"):
                cost = quad_cost(g, solve_bounded(g, self.problem.coef_lo, self.problem.coef_hi))
            out[row] = np.where(np.isfinite(cost), cost, np.inf)
        return out

    def index(self, f0: FloatArray, t: FloatArray) -> tuple[FloatArray, FloatArray]:
        return index_from_arc(f0, t, self.eta_lo, self.eta_hi, self.kappa_hi)

    def arc(self, eta: float, kappa: float) -> tuple[float, float]:
        f0, t = arc_from_index(eta, kappa, self.eta_lo, self.eta_hi, self.kappa_hi)
        return float(f0), float(t)

    def scan(self, sums: _Sums) -> list[list[tuple[float, float]]]:
        """Per channel, the best distinct (F0, t) grid points."""
        coarse = sums.binned(SCAN_BINS)
        f0, t = (a.ravel() for a in np.meshgrid(SCAN_F0, SCAN_T, indexing="ij"))
        eta, kappa = self.index(f0, t)
        f0_hi = float(SCAN_F0[-1])
        out = []
        for cost in self.costs(coarse, eta, kappa, list(range(len(self.pairs)))):
            chosen: list[tuple[float, float]] = []
            for j in np.argsort(cost):
                z = (f0[j] / f0_hi, t[j])
                if all(max(abs(z[0] - a / f0_hi), abs(z[1] - b)) >= START_SEPARATION for a, b in chosen):
                    chosen.append((float(f0[j]), float(t[j])))
                if len(chosen) >= POLISH_STARTS:
                    break
            out.append(chosen)
        return out

    def polish_channel(self, sums: _Sums, c: int, starts: list[tuple[float, float]]) -> tuple[float, float]:
        """BOBYQA in (F0, t) on channel c's exact grouped error from each start; the best (eta, kappa)."""
        lo, hi = np.array([0.0, 0.0]), np.array([arc_f0_max(self.eta_lo, self.eta_hi, self.kappa_hi), 1.0])

        def func(v: FloatArray, grad: FloatArray) -> float:
            eta, kappa = self.index(np.array([v[0]]), np.array([v[1]]))
            return float(self.costs(sums, eta, kappa, [c])[0, 0])

        best = (np.inf, 0.0, 0.0)
        for start in starts:
            v, val = _bobyqa(func, np.clip(np.array(start), lo, hi), lo, hi, POLISH_EVALS)
            if val < best[0]:
                best = (val, float(v[0]), float(v[1]))
        eta, kappa = self.index(np.array([best[1]]), np.array([best[2]]))
        return float(eta[0]), float(kappa[0])

    def joint_coords(self, x: FloatArray) -> FloatArray:
        """Shape parameters in the layout's search coordinates, then (F0, t) of each channel."""
        u = list(self.problem.layout.to_search(x)[self.shape_idx])
        for i_eta, i_kappa in self.pairs:
            u += self.arc(x[i_eta], x[i_kappa])
        return np.array(u)

    def from_joint(self, x: FloatArray, u: FloatArray) -> FloatArray:
        lay = self.problem.layout
        out = x.copy()
        k = len(self.shape_idx)
        out[self.shape_idx] = lay.from_search(_embed(lay.to_search(x), self.shape_idx, u[:k]))[self.shape_idx]
        for c, (i_eta, i_kappa) in enumerate(self.pairs):
            eta, kappa = self.index(u[k + 2 * c: k + 2 * c + 1], u[k + 2 * c + 1: k + 2 * c + 2])
            out[i_eta], out[i_kappa] = eta[0], kappa[0]
        return out

    def polish_joint(self, x: FloatArray) -> tuple[FloatArray, float]:
        """Every searched parameter at once, Fresnel in (F0, t), (kd, ks) projected at each trial:
        bounded trust-region least squares on the residuals (scipy ``least_squares``, ``trf``:
        Branch, Coleman & Li, SIAM J. Sci. Comput. 21(1), 1999). It converges fast at a small
        residual, where m's coupling with the weak Fresnel direction makes BOBYQA crawl (and the
        error, a square root, is a cone at a zero residual)."""
        p = self.problem
        lo_s, hi_s = p.layout.search_bounds(self.shape_idx)
        f0_hi = arc_f0_max(self.eta_lo, self.eta_hi, self.kappa_hi)
        lo = np.concatenate([lo_s, np.zeros(2 * len(self.pairs))])
        hi = np.concatenate([hi_s, np.tile([f0_hi, 1.0], len(self.pairs))])
        u0 = np.clip(self.joint_coords(x), lo, hi)
        r0 = p.residuals(p.projected(x[p.searched])[1])
        if r0 is None or r0.size <= u0.size:
            return x, BAD_ERROR

        def resid(u: FloatArray) -> FloatArray:
            r = p.residuals(p.projected(self.from_joint(x, u)[p.searched])[1])
            return np.full(r0.shape, NOT_FINITE_RESIDUAL) if r is None else r

        with np.errstate(all="ignore"):
            sol = least_squares(resid, u0, bounds=(lo, hi), method="trf", x_scale="jac",
                                max_nfev=JOINT_ITERATIONS, xtol=1e-12, ftol=1e-12, gtol=1e-12)
        err, x_new = p.projected(self.from_joint(x, np.clip(sol.x, lo, hi))[p.searched])
        return x_new, err


def _embed(u_full: FloatArray, idx: list[int], u: FloatArray) -> FloatArray:
    out = u_full.copy()
    out[idx] = u
    return out


def _bobyqa(func: Callable[[FloatArray, FloatArray], float], u0: FloatArray, lo: FloatArray,
            hi: FloatArray, maxeval: int, step: FloatArray | None = None) -> tuple[FloatArray, float]:
    """nlopt LN_BOBYQA (Powell 2009) in a box; the best point seen, also when nlopt gives up."""
    opt = nlopt.opt(nlopt.LN_BOBYQA, u0.size)
    opt.set_lower_bounds(lo)
    opt.set_upper_bounds(hi)
    opt.set_maxeval(int(maxeval))
    opt.set_xtol_abs(1e-12 * np.maximum(hi - lo, 1e-300))
    opt.set_ftol_rel(1e-14)
    opt.set_initial_step(step if step is not None else 0.02 * (hi - lo))
    best = [u0.copy(), func(u0, np.zeros(0))]

    def wrapped(u: FloatArray, grad: FloatArray) -> float:
        val = func(u, grad)
        val = val if np.isfinite(val) else BAD_ERROR
        if val < best[1]:
            best[0], best[1] = u.copy(), val
        return val

    opt.set_min_objective(wrapped)
    # nlopt's own runtime_error is not a subclass of Python's RuntimeError: name both.
    with contextlib.suppress(nlopt.RoundoffLimited, nlopt.runtime_error, RuntimeError, ValueError):
        opt.optimize(best[0].copy())
    return best[0], float(best[1])


def applies(problem: Problem) -> bool:
    """A microfacet conductor (per-channel eta and kappa) whose linear parameters are kd and ks,
    with bounds the arc coordinates can map onto (kappa from 0, 0 < eta_lo < eta_hi <= kappa_hi)."""
    m, lay = problem.model, problem.layout
    pairs = lay.channel_pairs("eta", "kappa")
    if not (isinstance(m, MicrofacetModel) and m.fresnel == "conductor" and problem.form is None
            and sorted(problem.coef_names) == ["kd", "ks"] and pairs):
        return False
    (eta_lo, eta_hi), (kappa_lo, kappa_hi) = (lay.entries[i].bounds for i in pairs[0])
    return kappa_lo == 0.0 and 0.0 < eta_lo < eta_hi <= kappa_hi


def refine_conductor(problem: Problem, x: FloatArray) -> tuple[FloatArray, float] | None:
    """From a searched optimum x (full vector, natural units): the scanned and polished one.

    Returns (x, error), the error the problem's own (projected) error at x, or None when the model
    is not a conductor this applies to. Every trial stays inside the bounds: the arc coordinates
    map onto the (eta, kappa) box and the shape parameters move in the layout's search box.
    """
    if not applies(problem):
        return None
    cond = _Conductor(problem)
    err, x = problem.projected(x[problem.searched])
    sums = cond.sums(x)
    trial = x.copy()
    for c, ((i_eta, i_kappa), starts) in enumerate(zip(cond.pairs, cond.scan(sums), strict=True)):
        here = cond.arc(x[i_eta], x[i_kappa])
        trial[i_eta], trial[i_kappa] = cond.polish_channel(sums, c, [here, *starts])
    per_channel_err, per_channel = problem.projected(trial[problem.searched])
    joint, joint_err = cond.polish_joint(per_channel)
    best_x, best_err = x, err  # each step is kept only if it lowers the error
    for cand, cand_err in ((per_channel, per_channel_err), (joint, joint_err)):
        if cand_err < best_err:
            best_x, best_err = cand, cand_err
    return best_x, best_err
