"""Greedy sequential Bayesian optimal design on whitened Jacobians (pure arrays, no models).

For posterior draws s = 1..S, candidate measurements n = 1..N with C channels each and P
parameters, ``Z[s, n]`` (C, P) is the Jacobian of the metric's value phi(f) with respect to the
parameters (search coordinates) divided by the noise standard deviation of each channel: the
Fisher information of measuring n is Z' Z (linearised model, normal noise). The current
posterior has covariance Sigma (P, P); measuring n would give

    Sigma_n = (Sigma^-1 + Z' Z)^-1,    log det Sigma - log det Sigma_n = log det(I_C + Z Sigma Z')

(the matrix determinant lemma). Two objectives (Chaloner & Verdinelli, "Bayesian experimental
design: a review", Statistical Science 10(3), 1995, Sec. 2.2 and 2.3, the Bayesian D- and
linear (V-)optimality criteria averaged over the prior, here the current posterior):

* ``params``: maximise E_s[log det(I + Z Sigma_s Z')], the Bayesian D-optimal criterion; for a
  linear-normal model this is twice the expected information gain (Lindley 1956) of the
  measurement, so D-optimal design and expected information gain agree here;
* ``render``: maximise the reduction of E_s[sum_q omega_q tr(G_sq Sigma_s G_sq')], the predicted
  variance of f over a cosine-weighted quadrature of the hemisphere (G the Jacobian of f there,
  H_s = sum_q omega_q G_sq' G_sq): by the Woodbury identity the reduction is
  tr((I + Z Sigma Z')^-1 Z Sigma H Sigma Z').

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

OBJECTIVES = ("params", "render")


@dataclass
class Design:
    """The chosen candidates in the order taken, each one's gain when taken (nats, or variance
    removed for ``render``), and every draw's covariance after all of them (S, P, P)."""

    order: list[int]
    gains: list[float]
    cov_after: FloatArray


def greedy(Z: FloatArray, cov: FloatArray, k: int, objective: str = "params",
           H: FloatArray | None = None, allowed: np.ndarray | None = None) -> Design:
    """Choose ``k`` of the N candidates of ``Z`` (S, N, C, P) against the prior covariance ``cov``
    ((P, P), or (S, P, P) one per draw); ``H`` (S, P, P) for the ``render`` objective; ``allowed``
    (N,) bool leaves candidates out."""
    if objective not in OBJECTIVES:
        raise BrdfdbError(f"unknown objective {objective!r}; choose one of {', '.join(OBJECTIVES)}")
    S, N, C, P = Z.shape
    free = np.ones(N, dtype=bool) if allowed is None else np.array(allowed, dtype=bool)
    if k > int(free.sum()):
        raise BrdfdbError(f"a budget of {k} is more than the {int(free.sum())} candidate direction pairs")
    if objective == "render" and H is None:
        raise BrdfdbError("the render objective needs the hemisphere's Jacobian (H)")
    sig = np.array(np.broadcast_to(cov, (S, P, P)), dtype=np.float64)
    order: list[int] = []
    gains: list[float] = []
    Zf = Z.reshape(S, N * C, P)
    for _ in range(k):
        score = _scores(Zf, sig, S, N, C, P, objective, H)
        score = np.where(free & np.isfinite(score), score, -np.inf)
        best = int(np.argmax(score))
        order.append(best)
        gains.append(float(score[best]))
        free[best] = False
        sig = _update(sig, Z[:, best])
    return Design(order, gains, sig)


def _scores(Zf: FloatArray, sig: FloatArray, S: int, N: int, C: int, P: int, objective: str,
            H: FloatArray | None) -> FloatArray:
    """The mean over draws of each candidate's criterion (N,)."""
    B = np.matmul(Zf, sig).reshape(S, N, C, P)  # Z Sigma
    Zr = Zf.reshape(S, N, C, P)
    M = np.einsum("snip,snjp->snij", B, Zr)  # Z Sigma Z'
    eye = np.eye(C)
    if objective == "params":
        sign, logdet = np.linalg.slogdet(eye + M)
        val = np.where(sign > 0, logdet, -np.inf)
        return val.mean(axis=0)
    assert H is not None
    BH = np.matmul(B.reshape(S, N * C, P), H).reshape(S, N, C, P)
    W = np.einsum("snip,snjp->snij", BH, B)  # Z Sigma H Sigma Z'
    red = np.trace(np.linalg.solve(eye + M, W), axis1=-2, axis2=-1)
    return red.mean(axis=0)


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
