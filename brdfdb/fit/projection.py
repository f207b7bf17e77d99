"""Variable projection: the linear colour parameters in closed form for given shape parameters.

With the model written f = B0 + sum_k a_k B_k (``Model.lobes``), a quadratic metric is, per
channel c, the quadratic S_c(a) = yy_c - 2 a.b_c + a' G_c a with the weighted Gram sums

    G_c[k, l] = sum_n omega_nc B_k B_l,   b_c[k] = sum_n omega_nc B_k (y - B0),
    yy_c = sum_n omega_nc (y - B0)^2,

so one trial of the non-linear parameters costs O(N K^2) for the sums and O(K^3) for the solve
(Golub & Pereyra, "The differentiation of pseudo-inverses and nonlinear least squares problems
whose variables separate", SIAM J. Numer. Anal. 10(2), 1973). The linear parameters are bounded
(non-negative colour, and the Param upper bound): with K <= 3 the bounded problem is solved
exactly by enumerating which bound each coefficient sits on (3^K candidates, all solved in one
batched call) and keeping the best feasible candidate; the true optimum is one of them.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from brdfdb.safemath import FloatArray

#: Ridge added to the free diagonal, relative to the mean diagonal, so a basis that is zero
#: on every sample (a lobe narrower than the sampling) gives coefficient 0 instead of a
#: singular-matrix error.
RIDGE_REL = 1e-13
#: Slack on the feasibility test of a candidate, relative to the bound span.
FEAS_TOL = 1e-12


@dataclass(frozen=True)
class GramSums:
    """G (C, K, K), b (C, K), yy (C,): the sufficient statistics of a quadratic fit."""

    G: FloatArray
    b: FloatArray
    yy: FloatArray


def gram_sums(bases: list[FloatArray], target: FloatArray, omega: FloatArray) -> GramSums:
    """Weighted Gram sums of bases (each (N, C) or (N, 1)) and target (N, C) under omega (N, C)."""
    n, c = target.shape
    cols = [np.broadcast_to(b, (n, c)) for b in bases] + [target]
    A = np.stack(cols, axis=0).transpose(2, 1, 0)  # (C, N, K+1)
    M = np.matmul(A.transpose(0, 2, 1) * omega.T[:, None, :], A)  # (C, K+1, K+1)
    k = len(bases)
    return GramSums(M[:, :k, :k], M[:, :k, k], M[:, k, k])


@lru_cache(maxsize=64)
def _candidates(lo: tuple[float, ...], hi: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(S, K) fixed flags and values: each coefficient free, at its lower or at its upper bound."""
    options = []
    for low, high in zip(lo, hi, strict=True):
        opts = [(False, 0.0)]
        if np.isfinite(low):
            opts.append((True, low))
        if np.isfinite(high):
            opts.append((True, high))
        options.append(opts)
    combos = list(itertools.product(*options))
    fixed = np.array([[f for f, _ in combo] for combo in combos], dtype=bool).reshape(len(combos), len(lo))
    value = np.array([[v for _, v in combo] for combo in combos], dtype=np.float64).reshape(fixed.shape)
    return fixed, value


def quad_cost(g: GramSums, a: FloatArray) -> FloatArray:
    """S_c(a) per channel, clipped at 0 (the exact value is a sum of squares)."""
    s = g.yy - 2.0 * np.einsum("ck,ck->c", g.b, a) + np.einsum("ck,ckl,cl->c", a, g.G, a)
    return np.maximum(s, 0.0)


def solve_bounded(g: GramSums, lo: tuple[float, ...], hi: tuple[float, ...]) -> FloatArray:
    """argmin_a S_c(a) subject to lo <= a <= hi, per channel: (C, K)."""
    c, k = g.b.shape
    if k == 0:
        return np.zeros((c, 0))
    lo_a, hi_a = np.asarray(lo), np.asarray(hi)
    ridge = RIDGE_REL * (np.trace(g.G, axis1=1, axis2=2) / k) + 1e-300
    eye = np.eye(k)
    a = np.linalg.solve(g.G + ridge[:, None, None] * eye, g.b[:, :, None])[:, :, 0]
    span = np.where(np.isfinite(hi_a - lo_a), hi_a - lo_a, np.maximum(np.abs(a), 1.0))
    slack = FEAS_TOL * span
    if np.all((a >= lo_a - slack) & (a <= hi_a + slack)):
        return np.clip(a, lo_a, hi_a)
    return _enumerate(g, lo, hi, ridge)


def _enumerate(g: GramSums, lo: tuple[float, ...], hi: tuple[float, ...], ridge: FloatArray) -> FloatArray:
    fixed, value = _candidates(tuple(lo), tuple(hi))  # (S, K)
    c, k = g.b.shape
    eye = np.eye(k)
    # Free rows keep G (the fixed columns then carry the fixed values); fixed rows say a_i = v_i.
    M = np.where(fixed[:, None, :, None], eye, g.G[None] + ridge[None, :, None, None] * eye)  # (S,C,K,K)
    rhs = np.where(fixed[:, None, :], value[:, None, :], g.b[None])  # (S, C, K)
    a = np.linalg.solve(M, rhs[..., None])[..., 0]
    lo_a, hi_a = np.asarray(lo), np.asarray(hi)
    span = np.where(np.isfinite(hi_a - lo_a), hi_a - lo_a, np.maximum(np.abs(a), 1.0))
    ok = np.all((a >= lo_a - FEAS_TOL * span) & (a <= hi_a + FEAS_TOL * span), axis=2)  # (S, C)
    a = np.clip(a, lo_a, hi_a)
    cost = g.yy[None] - 2.0 * np.einsum("sck,ck->sc", a, g.b) + np.einsum("sck,ckl,scl->sc", a, g.G, a)
    cost = np.where(ok, cost, np.inf)
    best = np.argmin(cost, axis=0)
    return a[best, np.arange(c)]


@lru_cache(maxsize=64)
def _active_sets(lo: tuple[float, ...], hi: tuple[float, ...], rows: tuple[tuple[float, ...], ...],
                 limits: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every set of at most K linearly independent constraints (box and extra rows), as KKT blocks.

    Returns A (S, K, K) active rows (zero rows pad), c (S, K) their limits, used (S, K) flags.
    Constraints are written r.a <= l: lower bounds as -e_k.a <= -lo_k.
    """
    k = len(lo)
    cons: list[tuple[np.ndarray, float]] = []
    for i in range(k):
        e = np.eye(k)[i]
        if np.isfinite(lo[i]):
            cons.append((-e, -lo[i]))
        if np.isfinite(hi[i]):
            cons.append((e, hi[i]))
    cons += [(np.asarray(r, np.float64), float(lim)) for r, lim in zip(rows, limits, strict=True)]
    sets_a, sets_c, sets_u = [], [], []
    for size in range(k + 1):
        for combo in itertools.combinations(range(len(cons)), size):
            R = np.array([cons[j][0] for j in combo]).reshape(size, k)
            if size and np.linalg.matrix_rank(R) < size:
                continue
            A, c, used = np.zeros((k, k)), np.zeros(k), np.zeros(k, dtype=bool)
            A[:size], c[:size], used[:size] = R, [cons[j][1] for j in combo], True
            sets_a.append(A)
            sets_c.append(c)
            sets_u.append(used)
    return np.array(sets_a), np.array(sets_c), np.array(sets_u)


def solve_constrained(g: GramSums, lo: tuple[float, ...], hi: tuple[float, ...],
                      rows: tuple[tuple[float, ...], ...] = (), limits: tuple[float, ...] = ()) -> FloatArray:
    """argmin_a S_c(a) subject to lo <= a <= hi and rows @ a <= limits, per channel: (C, K).

    Without extra rows this is :func:`solve_bounded`. With them: the box solution if it meets the
    rows (it then solves the tighter problem too), else every active set of at most K independent
    constraints is solved as an equality-constrained QP (KKT system, all in one batched call) and
    the cheapest feasible candidate kept; for positive definite G the optimum is one of them.
    """
    a = solve_bounded(g, lo, hi)
    if not rows:
        return a
    R, lim = np.asarray(rows, np.float64), np.asarray(limits, np.float64)
    if np.all(a @ R.T <= lim + FEAS_TOL * np.maximum(np.abs(lim), 1.0)):
        return a
    c, k = g.b.shape
    A, cv, used = _active_sets(tuple(lo), tuple(hi), tuple(map(tuple, rows)), tuple(limits))
    s = A.shape[0]
    ridge = RIDGE_REL * (np.trace(g.G, axis1=1, axis2=2) / k) + 1e-300
    Gr = g.G + ridge[:, None, None] * np.eye(k)
    M = np.zeros((s, c, 2 * k, 2 * k))
    M[:, :, :k, :k] = Gr[None]
    M[:, :, :k, k:] = A.transpose(0, 2, 1)[:, None]
    M[:, :, k:, :k] = A[:, None]
    M[:, :, k:, k:] = np.where(used, 0.0, 1.0)[:, None, :, None] * np.eye(k)  # unused multipliers = 0
    rhs = np.concatenate([np.broadcast_to(g.b[None], (s, c, k)), np.broadcast_to(cv[:, None], (s, c, k))],
                         axis=2)
    sol = np.linalg.solve(M, rhs[..., None])[..., 0][..., :k]  # (S, C, K)
    lo_a, hi_a = np.asarray(lo), np.asarray(hi)
    span = np.where(np.isfinite(hi_a - lo_a), hi_a - lo_a, np.maximum(np.abs(sol), 1.0))
    ok = np.all((sol >= lo_a - FEAS_TOL * span) & (sol <= hi_a + FEAS_TOL * span), axis=2)
    ok &= np.all(sol @ R.T <= lim + FEAS_TOL * np.maximum(np.abs(lim), 1.0), axis=2)
    sol = np.clip(sol, lo_a, hi_a)
    cost = -2.0 * np.einsum("sck,ck->sc", sol, g.b) + np.einsum("sck,ckl,scl->sc", sol, g.G, sol)
    best = np.argmin(np.where(ok, cost, np.inf), axis=0)
    return sol[best, np.arange(c)]
