"""Which direction pairs to measure next: the model's Jacobian at posterior draws, then the
greedy Bayesian design of :mod:`brdfdb.plan.design`.

Measuring a candidate pair gives C values (the fit's channels) whose residuals under the fit's
metric are normal with the fit's noise model (:mod:`brdfdb.fit.likelihood`): variance sigma^2
(``additive``, sigma drawn with the parameters) or a^2 + (b f phi'(f))^2 (``mixed``), sample
weight 1. The Jacobian of phi(f) (``l2``: f cos theta_i) with respect to the search coordinates
comes from forward differences at each posterior draw (one model evaluation per parameter on
geometry prepared once), and divided by the noise sd it is the whitened Jacobian of the design.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from brdfdb.errors import BrdfdbError
from brdfdb.plan.candidates import Candidates
from brdfdb.plan.design import Design, gram, greedy, shrinkage, small_logdet
from brdfdb.plan.posterior import PlanPosterior
from brdfdb.safemath import FloatArray

#: Forward-difference step in search coordinates: a fraction of the parameter's span (the
#: linear parameters are exact at any step; 1e-6 keeps a shape parameter's curvature error
#: near 1e-6 relative, far below what the design needs).
FD_STEP = 1e-6
#: Quadrature of the hemisphere for the render objective (degrees): pairs theta_i, theta_o
#: every QUAD_THETA_STEP, phi_o - phi_i every QUAD_PHI_STEP, weights cos theta_i dw_i dw_o.
QUAD_THETA_STEP = 10.0
QUAD_PHI_STEP = 20.0
QUAD_THETA_MAX = 85.0
#: Floor of a noise sd, relative to the largest, so that a zero-signal entry under the mixed
#: model never divides by 0 (its information is then large but finite).
NOISE_FLOOR_REL = 1e-9


@dataclass
class Plan:
    """The chosen pairs and what is predicted there.

    ``rows`` index the candidates in the order chosen; ``predicted`` and ``predicted_sd`` (K, C)
    are the posterior mean and sd of f at them (model values, sr^-1); ``noise_sd`` (K, C) the
    noise sd of one measurement of f there; ``gains`` each choice's criterion when taken;
    ``shrinkage`` (P,) the predicted ratio of each parameter's interval after to before;
    ``map_sd`` (N,), ``map_mean`` (N,) the current predicted sd and mean of f (channel mean) at
    every candidate, and ``map_gain`` (N,) the information of measuring only there (nats).
    """

    post: PlanPosterior
    candidates: Candidates
    objective: str
    rows: list[int]
    predicted: FloatArray
    predicted_sd: FloatArray
    noise_sd: FloatArray
    gains: list[float]
    shrinkage: FloatArray
    map_mean: FloatArray
    map_sd: FloatArray
    map_gain: FloatArray
    seconds: float

    @property
    def chosen(self) -> Candidates:
        return self.candidates.take(np.array(self.rows, dtype=int))


def plan(post: PlanPosterior, candidates: Candidates, budget: int, objective: str = "params") -> Plan:
    """Choose ``budget`` pairs of ``candidates`` (0: only the uncertainty map)."""
    t0 = time.perf_counter()
    if post.layout.size == 0:
        raise BrdfdbError(f"{post.model.key} has no parameters: there is nothing to plan for")
    if budget < 0:
        raise BrdfdbError(f"--budget {budget}: expected 0 (the uncertainty map) or more direction pairs")
    if budget > candidates.n:
        raise BrdfdbError(f"--budget {budget} is more than the {candidates.n:,} candidate direction pairs "
                          f"of {candidates.source}; ask for fewer, or allow more (--reachable, --phi-step)")
    wi, wo = candidates.directions()
    F, J = values_and_jacobian(post, post.draws, wi, wo)
    Z = whitened(post, F, J, wi[:, 2])
    H = _variance_weights(post, objective, F, J, wi[:, 2])
    design = greedy(Z, post.cov, budget, objective, H) if budget else Design([], [], np.broadcast_to(
        post.cov, (post.draws.shape[0], *post.cov.shape)).copy())
    map_gain = _single_gain(Z, post.cov)
    rows = np.array(design.order, dtype=int)
    mean, sd = predictions(post, wi[rows], wo[rows])
    return Plan(post=post, candidates=candidates, objective=objective, rows=design.order, predicted=mean,
                predicted_sd=sd, noise_sd=noise_sd_of_f(post, mean, wi[rows, 2]), gains=design.gains,
                shrinkage=shrinkage(post.cov, design.cov_after), map_mean=F.mean(axis=(0, 2)),
                map_sd=F.std(axis=0).mean(axis=1), map_gain=map_gain, seconds=time.perf_counter() - t0)


def values_and_jacobian(post: PlanPosterior, x: FloatArray, wi: FloatArray,
                        wo: FloatArray) -> tuple[FloatArray, FloatArray]:
    """f (S, N, C) at draws ``x`` (S, P) and its Jacobian (S, N, C, P) in search coordinates."""
    model = post.model
    geom = model.prepare(wi, wo)
    lo, hi = post.layout.search_bounds()
    S, P = x.shape
    F = np.empty((S, geom.n, len(post.channels)))
    J = np.empty((S, geom.n, len(post.channels), P))
    with np.errstate(all="ignore"):
        for s in range(S):
            u = post.layout.to_search(x[s])
            F[s] = _finite(model.eval_prepared(post.params(x[s]), geom))
            for p in range(P):
                h = FD_STEP * max(float(hi[p] - lo[p]), 1e-12)
                h = -h if u[p] + h > hi[p] else h  # step inside the bounds
                v = u.copy()
                v[p] += h
                J[s, :, :, p] = (_finite(model.eval_prepared(post.params(post.natural(v)), geom)) - F[s]) / h
    return F, J


def _finite(f: FloatArray) -> FloatArray:
    return np.where(np.isfinite(f), f, 0.0)


def whitened(post: PlanPosterior, F: FloatArray, J: FloatArray, cos_i: FloatArray) -> FloatArray:
    """Jacobian of phi(f) divided by each entry's noise sd (S, N, C, P)."""
    slope = np.stack([post.metric.slope(F[s], cos_i, post.scales) for s in range(F.shape[0])])
    sd = noise_sd_phi(post, F, slope)
    return np.nan_to_num(J * (slope / sd)[..., None], nan=0.0, posinf=0.0, neginf=0.0)


def noise_sd_phi(post: PlanPosterior, F: FloatArray, slope: FloatArray) -> FloatArray:
    """Noise sd (S, N, C) of one measurement's phi(f) under the fit's noise model."""
    if post.noise_kind == "mixed":
        g = np.abs(F * slope)
        var = post.noise_a**2 + (post.noise_b * g) ** 2
    else:
        var = np.broadcast_to((post.sigma**2)[:, None, None], F.shape)
    sd = np.sqrt(var)
    floor = NOISE_FLOOR_REL * max(float(np.max(sd, initial=0.0)), 1e-300)
    return np.maximum(sd, floor)


def noise_sd_of_f(post: PlanPosterior, f: FloatArray, cos_i: FloatArray) -> FloatArray:
    """Noise sd (K, C) of one measurement of f at predicted values ``f`` (K, C): the metric's
    noise mapped back through phi'(f)."""
    if f.shape[0] == 0:
        return np.zeros_like(f)
    slope = np.asarray(post.metric.slope(f, cos_i, post.scales))
    if post.noise_kind == "mixed":
        sd = noise_sd_phi(post, f[None], slope[None])[0]
    else:
        sd = np.full(f.shape, float(np.median(post.sigma)))
    return sd / np.maximum(np.abs(slope), 1e-300)


def predictions(post: PlanPosterior, wi: FloatArray, wo: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Posterior mean and sd of f (K, C) at K pairs, over up to PREDICT_DRAWS draws."""
    if wi.shape[0] == 0:
        z = np.zeros((0, len(post.channels)))
        return z, z.copy()
    geom = post.model.prepare(wi, wo)
    with np.errstate(all="ignore"):
        f = np.stack([_finite(post.model.eval_prepared(post.params(x), geom)) for x in post.more_draws])
    return f.mean(axis=0), f.std(axis=0)


def render_weights(post: PlanPosterior) -> FloatArray:
    """H_s (S, P, P): the cosine-weighted hemisphere sum of G' G, G the Jacobian of f."""
    from brdfdb.geometry import spherical_to_vector

    th = np.radians(np.arange(QUAD_THETA_STEP / 2, QUAD_THETA_MAX, QUAD_THETA_STEP))
    ph = np.radians(np.arange(0.0, 180.0 + 1e-9, QUAD_PHI_STEP))
    ti, to, po = np.meshgrid(th, th, ph, indexing="ij")
    wi = spherical_to_vector(ti.ravel(), np.zeros(ti.size))
    wo = spherical_to_vector(to.ravel(), po.ravel())
    omega = np.cos(ti.ravel()) * np.sin(ti.ravel()) * np.sin(to.ravel())  # cos theta_i dw_i dw_o
    omega = omega / omega.sum()
    _, G = values_and_jacobian(post, post.draws, wi, wo)
    return np.einsum("q,sqcp,sqcr->spr", omega, G, G)


def _variance_weights(post: PlanPosterior, objective: str, F: FloatArray, J: FloatArray,
                      cos_i: FloatArray) -> FloatArray | None:
    """H of a variance-reducing objective (None for params)."""
    if objective == "render":
        return render_weights(post)
    if objective == "error":
        return error_weights(post, F, J, cos_i)
    return None


def error_weights(post: PlanPosterior, F: FloatArray, J: FloatArray, cos_i: FloatArray) -> FloatArray:
    """H_s (S, P, P): the mean over the candidates' entries of G' G, G the Jacobian of the
    metric's value phi(f) (J times phi'(f)): tr(Sigma H) is then the parameter part of the fit's
    expected squared metric error on every candidate."""
    slope = np.stack([post.metric.slope(F[s], cos_i, post.scales) for s in range(F.shape[0])])
    G = J * slope[..., None]
    S, N, C, P = G.shape
    Gf = G.reshape(S, N * C, P)
    return np.matmul(np.swapaxes(Gf, 1, 2), Gf) / max(N * C, 1)


def _single_gain(Z: FloatArray, cov: FloatArray) -> FloatArray:
    """Information (nats) of measuring each candidate alone, mean over draws: 0.5 log det(I + Z S Z')."""
    S, N, C, P = Z.shape
    B = np.matmul(Z.reshape(S, N * C, P), cov).reshape(S, N, C, P)
    logdet = small_logdet(gram(B, Z) + np.eye(C))
    return 0.5 * np.where(np.isfinite(logdet), logdet, 0.0).mean(axis=0)
