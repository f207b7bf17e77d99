"""Greedy sequential Bayesian optimal design on whitened Jacobians (pure arrays, no models).

For posterior draws s = 1..S, candidate measurements n = 1..N with C channels each and P
parameters, ``Z[s, n]`` (C, P) is the Jacobian of the metric's value phi(f) with respect to the
parameters (search coordinates) divided by the noise standard deviation of each channel: the
Fisher information of measuring n is Z' Z (linearised model, normal noise). The current
posterior has covariance Sigma (P, P); measuring n would give

    Sigma_n = (Sigma^-1 + Z' Z)^-1,    log det Sigma - log det Sigma_n = log det(I_C + Z Sigma Z')

(the matrix determinant lemma). Three objectives (Chaloner & Verdinelli, "Bayesian experimental
design: a review", Statistical Science 10(3), 1995, Sec. 2.2 and 2.3, the Bayesian D- and
linear (V-)optimality criteria averaged over the prior, here the current posterior):

* ``params``: maximise E_s[log det(I + Z Sigma_s Z')], the Bayesian D-optimal criterion; for a
  linear-normal model this is twice the expected information gain (Lindley 1956) of the
  measurement, so D-optimal design and expected information gain agree here;
* ``render``: maximise the reduction of E_s[sum_q omega_q tr(G_sq Sigma_s G_sq')], the predicted
  variance of f over a cosine-weighted quadrature of the hemisphere (G the Jacobian of f there,
  H_s = sum_q omega_q G_sq' G_sq): by the Woodbury identity the reduction is
  tr((I + Z Sigma Z')^-1 Z Sigma H Sigma Z');
* ``error``: the same reduction with H_s the mean over the candidates of G_sn' G_sn, G the
  Jacobian of the fit's metric value phi(f) there: the parameter part of the fit's expected
  squared error on every reachable pair (linearised), the V-optimality of the metric itself.

The choice is greedy and sequential: the best candidate is taken, every draw's covariance is
updated as if it had been measured (Woodbury again), and the next is chosen against the updated
posterior, without repeats. The information gain of a Gaussian model is submodular in the set
measured (Krause, Singh & Guestrin, JMLR 9, 2008, Sec. 4), so the greedy set is within a factor
1 - 1/e of the best K-subset (Nemhauser, Wolsey & Fisher, Math. Programming 14, 1978); on linear
models it reaches the known D-optimal designs (tests/plan/test_design.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from brdfdb.errors import BrdfdbError
from brdfdb.safemath import FloatArray

OBJECTIVES = ("params", "render", "error")


@dataclass
class Design:
    """The chosen candidates in the order taken, each one's gain when taken (nats, or variance
    removed for ``render``), and every draw's covariance after all of them (S, P, P)."""

    order: list[int]
    gains: list[float]
    cov_after: FloatArray


#: Candidates re-scored per step by the lazy greedy choice (the rest keep their earlier score).
LAZY_TOP = 256


def greedy(Z: FloatArray, cov: FloatArray, k: int, objective: str = "params",
           H: FloatArray | None = None, allowed: np.ndarray | None = None, lazy: bool = True,
           incremental: bool = True) -> Design:
    """Choose ``k`` of the N candidates of ``Z`` (S, N, C, P) against the prior covariance ``cov``
    ((P, P), or (S, P, P) one per draw); ``H`` (S, P, P) for ``render`` and ``error``; ``allowed``
    (N,) bool leaves candidates out.

    ``params`` is chosen lazily (Minoux, "Accelerated greedy algorithms for maximizing submodular
    set functions", 1978): a candidate's gain can only fall as others are measured, so its last
    score bounds its present one; each step re-scores the ``LAZY_TOP`` best bounds and takes the
    best of them when it beats every other bound (else it scores all). The choice is the plain
    greedy one. A variance reduction (render, error) need not be submodular: every candidate is
    scored at every step, from Z Sigma and Z Sigma H kept up to date by the rank-C update of each
    choice (:func:`_greedy_variance`; ``incremental=False`` recomputes them, the same choice).
    """
    if objective not in OBJECTIVES:
        raise BrdfdbError(f"unknown objective {objective!r}; choose one of {', '.join(OBJECTIVES)}")
    S, N, _, P = Z.shape
    free = np.ones(N, dtype=bool) if allowed is None else np.array(allowed, dtype=bool)
    if k > int(free.sum()):
        raise BrdfdbError(f"a budget of {k} is more than the {int(free.sum())} candidate direction pairs")
    if objective != "params" and H is None:
        raise BrdfdbError(f"the {objective} objective needs the weights of the variance it reduces (H)")
    sig = np.array(np.broadcast_to(cov, (S, P, P)), dtype=np.float64)
    if objective != "params" and incremental:
        assert H is not None
        return _greedy_variance(Z, sig, k, H, free)
    order: list[int] = []
    gains: list[float] = []
    bound: FloatArray | None = None
    lazy = lazy and objective == "params"
    for _ in range(k):
        best, score, bound = _pick(Z, sig, objective, H, free, bound if lazy else None)
        order.append(best)
        gains.append(score)
        free[best] = False
        sig = _update(sig, Z[:, best])
    return Design(order, gains, sig)


def _pick(Z: FloatArray, sig: FloatArray, objective: str, H: FloatArray | None, free: np.ndarray,
          bound: FloatArray | None) -> tuple[int, float, FloatArray]:
    """The best free candidate, its score, and every candidate's score or upper bound."""
    if bound is not None:
        idx = np.flatnonzero(free)
        ranked = idx[np.argsort(-bound[idx], kind="stable")]
        top = ranked[:LAZY_TOP]
        fresh = _scores(Z[:, top], sig, objective, H)
        bound = bound.copy()
        bound[top] = np.where(np.isfinite(fresh), fresh, -np.inf)
        j = int(np.argmax(bound[top]))
        rest = bound[ranked[LAZY_TOP]] if ranked.size > LAZY_TOP else -np.inf
        if bound[top[j]] >= rest:
            return int(top[j]), float(bound[top[j]]), bound
    score = _scores(Z, sig, objective, H)
    score = np.where(free & np.isfinite(score), score, -np.inf)
    best = int(np.argmax(score))
    return best, float(score[best]), score


def _scores(Z: FloatArray, sig: FloatArray, objective: str, H: FloatArray | None) -> FloatArray:
    """The mean over draws of each candidate's criterion (N,) for Z (S, N, C, P)."""
    S, N, C, P = Z.shape
    B = np.matmul(Z.reshape(S, N * C, P), sig).reshape(S, N, C, P)  # Z Sigma
    A = gram(B, Z) + np.eye(C)  # I + Z Sigma Z'
    if objective == "params":
        return small_logdet(A).mean(axis=0)
    assert H is not None
    BH = np.matmul(B.reshape(S, N * C, P), H).reshape(S, N, C, P)
    W = gram(BH, B)  # Z Sigma H Sigma Z'
    return np.einsum("snij,snji->sn", small_inverse(A), W).mean(axis=0)


def _greedy_variance(Z: FloatArray, sig: FloatArray, k: int, H: FloatArray, free: np.ndarray) -> Design:
    """The greedy choice under a variance objective with B = Z Sigma and BH = B H (S, N C, P)
    updated per choice instead of recomputed: measuring z* turns Sigma into
    Sigma - b*' M^-1 b* (b* = z* Sigma, M = I + b* z*'), so B into B - (Z b*') M^-1 b* and BH
    into B H - (Z b*') M^-1 (b* H): O(S N C^2 P) per step against O(S N C P^2)."""
    S, N, C, P = Z.shape
    Zf = Z.reshape(S, N * C, P)
    B = np.matmul(Zf, sig)
    BH = np.matmul(B, H)
    order: list[int] = []
    gains: list[float] = []
    for _ in range(k):
        score = _variance_scores(Z, B.reshape(S, N, C, P), BH.reshape(S, N, C, P))
        score = np.where(free & np.isfinite(score), score, -np.inf)
        best = int(np.argmax(score))
        order.append(best)
        gains.append(float(score[best]))
        free[best] = False
        rows = slice(best * C, (best + 1) * C)
        z, b, bh = Z[:, best], B[:, rows], BH[:, rows]  # (S, C, P)
        M = np.matmul(b, np.swapaxes(z, 1, 2)) + np.eye(C)  # I + z Sigma z'
        G = np.matmul(Zf, np.swapaxes(b, 1, 2))  # Z b*' (S, N C, C)
        _subtract_product(B, G, np.linalg.solve(M, b))
        _subtract_product(BH, G, np.linalg.solve(M, bh))
        sig = _update(sig, z)
    return Design(order, gains, sig)


def _subtract_product(X: FloatArray, G: FloatArray, Y: FloatArray) -> None:
    """X -= G Y in place for stacks G (S, M, C), Y (S, C, P); one channel by broadcasting (a
    stacked product with an inner dimension of 1 costs several times more)."""
    if G.shape[-1] == 1:
        X -= G * Y
    else:
        X -= np.matmul(G, Y)


def _variance_scores(Z: FloatArray, B: FloatArray, BH: FloatArray) -> FloatArray:
    """tr((I + Z Sigma Z')^-1 Z Sigma H Sigma Z') per candidate (N,), mean over draws, from
    B = Z Sigma and BH = B H (S, N, C, P); one channel without the stacked 1 x 1 matrices."""
    if Z.shape[2] == 1:
        A = 1.0 + np.einsum("snp,snp->sn", B[:, :, 0], Z[:, :, 0])
        return (np.einsum("snp,snp->sn", BH[:, :, 0], B[:, :, 0]) / A).mean(axis=0)
    A = gram(B, Z) + np.eye(Z.shape[2])
    return np.einsum("snij,snji->sn", small_inverse(A), gram(BH, B)).mean(axis=0)


def gram(X: FloatArray, Y: FloatArray) -> FloatArray:
    """X Y' over the last axis for stacks of (C, P) matrices: (..., C, C) (numpy's stacked matmul:
    the fastest of einsum, products and sums, and matmul on this machine, 2-3x)."""
    return np.matmul(X, np.swapaxes(Y, -1, -2))


def small_logdet(A: FloatArray) -> FloatArray:
    """log det of a stack of symmetric positive definite (C, C) matrices; closed form for C <= 3
    (numpy's batched LU costs microseconds per 3 x 3 matrix); -inf where not positive."""
    C = A.shape[-1]
    if C == 1:
        d = A[..., 0, 0]
    elif C == 2:
        d = A[..., 0, 0] * A[..., 1, 1] - A[..., 0, 1] * A[..., 1, 0]
    elif C == 3:
        d = _det3(A)
    else:
        sign, logdet = np.linalg.slogdet(A)
        return np.where(sign > 0, logdet, -np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(d > 0, np.log(np.where(d > 0, d, 1.0)), -np.inf)


def _det3(A: FloatArray) -> FloatArray:
    a = A
    return (a[..., 0, 0] * (a[..., 1, 1] * a[..., 2, 2] - a[..., 1, 2] * a[..., 2, 1])
            - a[..., 0, 1] * (a[..., 1, 0] * a[..., 2, 2] - a[..., 1, 2] * a[..., 2, 0])
            + a[..., 0, 2] * (a[..., 1, 0] * a[..., 2, 1] - a[..., 1, 1] * a[..., 2, 0]))


def small_inverse(A: FloatArray) -> FloatArray:
    """Inverse of a stack of (C, C) matrices (I + a positive semidefinite one: never singular);
    adjugate over determinant for C <= 3, numpy beyond."""
    C = A.shape[-1]
    if C == 1:
        return 1.0 / A
    if C > 3:
        return np.linalg.inv(A)
    adj = np.empty_like(A)
    if C == 2:
        adj[..., 0, 0], adj[..., 1, 1] = A[..., 1, 1], A[..., 0, 0]
        adj[..., 0, 1], adj[..., 1, 0] = -A[..., 0, 1], -A[..., 1, 0]
        det = A[..., 0, 0] * A[..., 1, 1] - A[..., 0, 1] * A[..., 1, 0]
    else:
        for i in range(3):
            for j in range(3):
                r = [k for k in range(3) if k != j]  # the cofactor of (j, i) gives adj[i, j]
                c = [k for k in range(3) if k != i]
                minor = A[..., r[0], c[0]] * A[..., r[1], c[1]] - A[..., r[0], c[1]] * A[..., r[1], c[0]]
                adj[..., i, j] = minor if (i + j) % 2 == 0 else -minor
        det = _det3(A)
    return adj / det[..., None, None]


def _update(sig: FloatArray, z: FloatArray) -> FloatArray:
    """Every draw's covariance after measuring one candidate with whitened Jacobian z (S, C, P)."""
    B = np.matmul(z, sig)  # (S, C, P)
    M = np.matmul(B, np.swapaxes(z, 1, 2)) + np.eye(z.shape[1])  # (S, C, C)
    new = sig - np.matmul(np.swapaxes(B, 1, 2), np.linalg.solve(M, B))
    return 0.5 * (new + np.swapaxes(new, 1, 2))  # symmetric against round-off


def shrinkage(cov_before: FloatArray, cov_after: FloatArray) -> FloatArray:
    """Predicted ratio of each parameter's posterior sd after to before (P,), mean over draws;
    a 68% interval narrows by this factor."""
    before = np.sqrt(np.maximum(np.diagonal(np.broadcast_to(cov_before, cov_after.shape), axis1=1, axis2=2),
                                1e-300))
    after = np.sqrt(np.maximum(np.diagonal(cov_after, axis1=1, axis2=2), 0.0))
    return np.clip(after / before, 0.0, 1.0).mean(axis=0)
