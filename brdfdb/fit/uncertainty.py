"""Posterior uncertainty with emcee (Foreman-Mackey, Hogg, Lang & Goodman, PASP 125, 2013).

The posterior (:mod:`brdfdb.fit.likelihood`) covers every parameter and the noise scale sigma.
Walkers start from the Laplace approximation at the optimum (Gauss-Newton Hessian of the
metric's residuals). Two emcee moves are mixed:

* an independence Metropolis-Hastings proposal from a multivariate Student t (``T_DOF`` degrees
  of freedom) centred on the optimum with the Laplace covariance (Tierney, "Markov chains for
  exploring posterior distributions", Ann. Stat. 22(4), 1994, Sec. 2.3.3): when the posterior is
  nearly normal, as it is for hundreds of samples or more, its autocorrelation time is a few steps;
* the affine-invariant stretch move (Goodman & Weare, CAMCoS 5(1), 2010) with weight
  ``STRETCH_SHARE``, which keeps the chain moving where the Laplace picture is wrong.

The chain grows until it is at least ``TAU_MULTIPLE`` integrated autocorrelation times long
after burn-in (emcee's guidance, ``emcee.autocorr.integrated_time``), or until
``max_steps``/``max_time_s``; a shorter chain is reported and the result says so in its
warnings. The time limit covers everything here and is read after every step; the emulator and
the noise polish are skipped when they would take more than their share of it, and when not even
the walkers and one step fit, the intervals are the Laplace approximation's (said so). Reported
per parameter: the 2.5/16/50/84/97.5 percentiles, tau and the effective sample size (walkers x
kept steps / tau); and the noise model with its a and b (:func:`brdfdb.fit.likelihood.fit_noise`).
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time
from collections.abc import Callable, Iterator

import emcee
import numpy as np

from brdfdb.fit.diagnostics import jacobian
from brdfdb.fit.likelihood import (
    DEFAULT_NOISE,
    NoiseModel,
    Posterior,
    best_fit_error,
    data_rms,
    fit_noise,
)
from brdfdb.fit.objective import BAD_ERROR, Problem
from brdfdb.fit.optimize import POLISH_EVALS_PER_DIM, parse_optimizer, polish_all, search_shape
from brdfdb.fit.result import PERCENTILES, FitResult
from brdfdb.records.warnings import FitWarning, WarningKind, register
from brdfdb.safemath import FloatArray

#: Chain length after burn-in, in integrated autocorrelation times (emcee documentation).
TAU_MULTIPLE = 50.0
#: Effective samples per parameter wanted before stopping.
MIN_ESS = 1000.0
#: Steps per chunk between convergence checks; burn-in is BURN_TAUS tau (at least BURN_MIN).
CHUNK_STEPS = 100
#: Steps of the first (adaptation) chain, discarded: the proposal is re-fitted to it.
ADAPT_STEPS = 100
#: Walkers whose autocorrelation estimates tau (evenly spaced; all when fewer).
TAU_WALKERS = 64
BURN_TAUS = 5.0
BURN_MIN = 20
DEFAULT_MAX_STEPS = 5000
DEFAULT_MAX_TIME_S = 10.0
#: Student-t degrees of freedom of the independence proposal (heavier tails than the target).
T_DOF = 5.0
#: Weight of the stretch move in the move mixture.
STRETCH_SHARE = 0.3
#: Acceptance fraction under which the sampler is reported as struggling.
LOW_ACCEPTANCE = 0.1
#: Evaluations per parameter of the polish under a non-quadratic metric's noise weights (as the
#: fitter's own polish, brdfdb.fit.fitter.POLISH_EVALS_PER_PARAM).
POLISH_EVALS_PER_PARAM = 60
#: Share of the time limit that the polish under the noise weights may take (else it is skipped:
#: the linear parameters are still re-solved, and the adaptation stage re-centres the proposal).
NOISE_POLISH_SHARE = 0.2
#: Share of the time limit that building the Gram-sum emulator may take (else: exact sums).
EMULATOR_SHARE = 0.3
#: Steps (after the initial walkers) that must fit the time left, timed by one call, for a
#: chain to run at all: a shorter chain is no sample (most walkers never move), so the intervals
#: are then the Laplace approximation's.
MIN_CHAIN_STEPS = 2 * BURN_MIN
#: Rounds of redrawing initial walkers whose log-probability is -inf.
INIT_REDRAWS = 100


def laplace_covariance(problem: Problem, post: Posterior, x: FloatArray) -> FloatArray:
    """Covariance (P+1, P+1) of the normal approximation, in sampler coordinates.

    Cov = sigma^2 / n (J'J)^-1 with sigma^2 = E^2 at the optimum (its maximum-likelihood value)
    and Var(log10 sigma) = 1 / (2 n ln(10)^2). Directions the data does not constrain are capped
    to a quarter of the parameter's span.
    """
    p = problem.layout.size
    cov = np.zeros((p + 1, p + 1))
    e2 = best_fit_error(problem, x) ** 2
    J = jacobian(problem, x)
    span = np.where(np.isfinite(post.hi - post.lo), post.hi - post.lo, np.maximum(np.abs(x), 1.0))
    cap = span / 4.0
    if J is None:
        cov[:p, :p] = np.diag(cap**2)
    else:
        lam, V = np.linalg.eigh(J.T @ J)
        lam = np.maximum(lam, max(float(lam.max()), 1e-300) * 1e-14)
        c = (V / lam) @ V.T * e2 / post.n_eff
        sd = np.sqrt(np.maximum(np.diag(c), 1e-300))
        shrink = np.minimum(1.0, cap / sd)
        cov[:p, :p] = c * np.outer(shrink, shrink)
    cov[p, p] = 1.0 / (2.0 * max(post.n_eff, 1) * np.log(10.0) ** 2)
    return cov


def independence_move(mu: FloatArray, cov: FloatArray, dof: float = T_DOF) -> emcee.moves.MHMove:
    """emcee MH move proposing from a fixed multivariate t (mu, cov, dof)."""
    L = np.linalg.cholesky(cov + 1e-300 * np.eye(cov.shape[0]))
    Linv = np.linalg.inv(L)
    d = mu.size

    def log_q(x: FloatArray) -> FloatArray:
        z = (x - mu) @ Linv.T
        return -0.5 * (dof + d) * np.log1p(np.sum(z * z, axis=1) / dof)

    def propose(coords: FloatArray, random: np.random.RandomState) -> tuple[FloatArray, FloatArray]:
        w = coords.shape[0]
        z = random.standard_normal((w, d)) * np.sqrt(dof / random.chisquare(dof, size=(w, 1)))
        new = mu + z @ L.T
        return new, log_q(coords) - log_q(new)

    return emcee.moves.MHMove(propose)


def _initial(mu: FloatArray, cov: FloatArray, post: Posterior, walkers: int, rng: np.random.Generator,
             clock: Callable[[], float], deadline: float) -> emcee.State:
    """Walkers drawn from the Laplace normal, the ones with log-probability -inf redrawn (up to
    ``INIT_REDRAWS`` rounds, or until the deadline), all of them evaluated in one call per round.

    The state carries the log-probabilities, so emcee does not evaluate the walkers again: with
    an exact likelihood on large data one walker costs a model evaluation.
    """
    lo = np.append(post.lo, post.s_lo)
    hi = np.append(post.hi, post.s_hi)
    L = np.linalg.cholesky(cov + 1e-300 * np.eye(mu.size))
    p0 = np.clip(mu + rng.standard_normal((walkers, mu.size)) @ L.T, lo, hi)
    lp = post(p0)
    for _ in range(INIT_REDRAWS):
        bad = ~np.isfinite(lp)
        if not bad.any() or clock() >= deadline:
            break
        p0[bad] = np.clip(mu + rng.standard_normal((int(bad.sum()), mu.size)) @ L.T, lo, hi)
        lp[bad] = post(p0[bad])
    return emcee.State(p0, log_prob=lp)


def integrated_time(chain: FloatArray, c: float = 5.0) -> tuple[FloatArray, np.ndarray]:
    """Integrated autocorrelation time per dimension of a (steps, walkers, D) chain, and which
    dimensions have a walker that never moved.

    The estimator of ``emcee.autocorr.integrated_time`` (the walker-averaged normalised
    autocorrelation, summed up to Sokal's automatic window M >= c tau; Goodman & Weare 2010,
    Foreman-Mackey et al. 2013), computed with one FFT over every walker and dimension instead of
    one per pair. A walker whose coordinate is constant over the chain has no autocorrelation
    (emcee divides 0 by 0 there); such a dimension gets tau = the chain length (not converged)
    and is flagged, so the caller can say so in the fit's warnings.
    """
    n = chain.shape[0]
    x = chain - chain.mean(axis=0)
    nfft = 1 << int(2 * n - 1).bit_length()
    spec = np.fft.rfft(x, n=nfft, axis=0)
    acf = np.fft.irfft(spec.real**2 + spec.imag**2, n=nfft, axis=0)[:n]  # (n, W, D)
    var = acf[0]
    moved = var > 1e-300 * np.maximum(np.abs(chain).max(axis=0) ** 2, 1e-300)
    stuck = ~np.all(moved, axis=0)  # (D,)
    f = np.mean(acf / np.where(moved, var, 1.0), axis=1)  # (n, D)
    taus = 2.0 * np.cumsum(f, axis=0) - 1.0
    tau = np.empty(chain.shape[2])
    lags = np.arange(n)
    for d in range(chain.shape[2]):
        inside = lags < c * taus[:, d]
        window = int(np.argmin(inside)) if np.any(inside) and not np.all(inside) else n - 1
        tau[d] = taus[window, d]
    ok = np.isfinite(tau) & (tau > 0) & ~stuck
    return np.where(ok, tau, float(n)), stuck


def _adapted(mu: FloatArray, cov: FloatArray, chain: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Mean and covariance of the proposal from a first chain (its second half, all walkers).

    Where the Laplace picture is wrong (a parameter against its bound, a curved or funnel-shaped
    posterior) its covariance makes the independence proposal miss and the chain crawl; the
    sample covariance of a first chain fixes that (adaptive independence sampler, e.g. Holden,
    Hauge & Holden, Ann. Appl. Probab. 19(1), 2009). The kernel is fixed after adaptation and the
    first chain is discarded as burn-in, so the kept chain is an ordinary MH chain. Coordinates
    that did not move keep their Laplace variance.
    """
    flat = chain[chain.shape[0] // 2:].reshape(-1, chain.shape[-1])
    if flat.shape[0] < 4 * flat.shape[1]:
        return mu, cov
    mu_a = flat.mean(axis=0)
    cov_a = np.cov(flat, rowvar=False).reshape(mu.size, mu.size)
    d = np.diag(cov_a).copy()
    dead = ~(d > 1e-12 * np.maximum(np.diag(cov), 1e-300))
    if np.any(dead):
        cov_a[dead, :] = 0.0
        cov_a[:, dead] = 0.0
        cov_a[dead, dead] = np.diag(cov)[dead]
        mu_a[dead] = mu[dead]
    lam, V = np.linalg.eigh(cov_a)
    lam = np.maximum(lam, max(float(lam.max()), 1e-300) * 1e-12)
    return mu_a, (V * lam) @ V.T


def _sampler(post: Posterior, nw: int, mu: FloatArray, cov: FloatArray,
             rng: np.random.Generator) -> emcee.EnsembleSampler:
    sampler = emcee.EnsembleSampler(nw, post.ndim, post, vectorize=True, moves=[
        (independence_move(mu, cov), 1.0 - STRETCH_SHARE), (emcee.moves.StretchMove(), STRETCH_SHARE)])
    sampler.random_state = np.random.RandomState(int(rng.integers(2**31))).get_state()
    return sampler


def sample_posterior(problem: Problem, result: FitResult, x: FloatArray, rng: np.random.Generator,
                     walkers: int | None = None, max_steps: int | None = None,
                     max_time_s: float = DEFAULT_MAX_TIME_S, noise: str = DEFAULT_NOISE,
                     clock: Callable[[], float] = time.perf_counter) -> None:
    """Run emcee around the optimum x and fill the result's intervals, summary and warnings.

    First the noise model (:func:`brdfdb.fit.likelihood.fit_noise`; a heteroscedastic one moves
    the optimum, which is polished again under its weights). Then two stages: ``ADAPT_STEPS``
    steps with the Laplace proposal, then (proposal re-centred and re-scaled on that chain,
    :func:`_adapted`) the kept chain, grown until it is ``TAU_MULTIPLE`` tau long with
    ``MIN_ESS`` effective samples per parameter, or ``max_steps`` / ``max_time_s`` is reached.
    ``clock`` is read after every step (:func:`_advance`): the time limit is overshot by at
    most one step plus the final autocorrelation estimate and summary. ``mcmc.stopped_by`` says
    which ended the chain: ``long enough``, ``time limit`` or ``step limit``.
    """
    if not data_rms(problem) > 0:  # the fitter reports it as mcmc-failed, the optimum kept
        raise ValueError("every value the fit uses is 0: the noise scale sigma has no scale to be sampled "
                         "against")
    t0 = clock()
    deadline = t0 + max_time_s
    noise_model, problem, x = _noise_problem(problem, x, noise, rng, NOISE_POLISH_SHARE * max_time_s)
    post = Posterior(problem, x)
    mu = np.append(np.clip(problem.layout.to_search(x), post.lo, post.hi),
                   np.log10(best_fit_error(problem, x)))
    cov = laplace_covariance(problem, post, x)
    how = post.build_emulator(mu[:-1], np.sqrt(np.diag(cov))[:-1], rng, 10.0 ** mu[-1],
                              budget_s=EMULATOR_SHARE * max_time_s, clock=clock)
    nw = walkers or max(16, 4 * post.ndim)
    nw += nw % 2
    limit = max_steps or DEFAULT_MAX_STEPS
    t = clock()
    post(mu[None])
    # an emulated (or closed-form) likelihood evaluates all walkers in one vectorised call; an
    # exact one costs a model evaluation per walker
    step_s = (clock() - t) * (1 if post.emulator is not None else nw)
    if (1 + MIN_CHAIN_STEPS) * step_s > deadline - clock():  # the walkers and a short chain
        _laplace_only(problem, result, post, mu, cov, how, noise_model, step_s, max_time_s, clock() - t0)
        return
    state = _initial(mu, cov, post, nw, rng, clock, deadline)
    adapt = min(ADAPT_STEPS, limit // 4)
    done_steps = 0
    out_of_time = False
    sampler: emcee.EnsembleSampler | None = None
    if adapt >= BURN_MIN:
        first = _sampler(post, nw, mu, cov, rng)
        state, out_of_time = _advance(first, state, adapt, post, clock, deadline)
        if out_of_time:  # no time for a second chain: the first is an MH chain too, report it
            sampler = first
        else:
            mu, cov = _adapted(mu, cov, first.get_chain())
            done_steps = adapt
    if sampler is None:
        sampler = _sampler(post, nw, mu, cov, rng)
    tau: FloatArray | None = None
    burn = BURN_MIN
    while True:
        if not out_of_time:
            todo = min(CHUNK_STEPS, limit - done_steps - sampler.iteration)
            state, out_of_time = _advance(sampler, state, todo, post, clock, deadline)
        n = sampler.iteration
        over = done_steps + n >= limit or out_of_time
        # No estimate of tau until the chain could be long enough by the last one (each costs
        # FFTs of walkers x dimensions x steps).
        if tau is not None and not over and n - burn < TAU_MULTIPLE * tau.max():
            continue
        chain = sampler.get_chain()
        burn, tau, stuck = _burn_and_tau(chain, tau)
        enough = _long_enough(chain, burn, tau, nw)
        if over or enough:
            break
    stopped = "long enough" if enough else "time limit" if out_of_time else "step limit"
    _summarise(problem, result, post, sampler, burn, tau, stuck, how, clock() - t0, done_steps)
    _noise_summary(result, noise_model, post, 10.0 ** sampler.get_chain(discard=burn)[..., -1].ravel())
    result.mcmc.update({"stopped_by": stopped, "max_time_s": max_time_s, "max_steps": limit})
    if stopped == "time limit":
        result.warnings.append(mcmc_time_limit(max_time_s, done_steps + sampler.iteration))
        result.mcmc["time_s"] = result.uncertainty_time_s = clock() - t0


def _advance(sampler: emcee.EnsembleSampler, state: emcee.State, steps: int, post: Posterior,
             clock: Callable[[], float], deadline: float) -> tuple[emcee.State, bool]:
    """Up to ``steps`` steps, the clock read after each; (last state, whether time ran out).

    One step is always taken (a summary needs a chain). A Ctrl-C held back by the posterior is
    raised here, after the step it interrupted.
    """
    last = state
    with _sigint_held(post):
        for last in sampler.sample(state, iterations=max(steps, 1), progress=False):
            if post.interrupted:
                break
            if clock() >= deadline:
                return last, True
    _raise_if_interrupted(post)
    return last, False


@contextlib.contextmanager
def _sigint_held(post: Posterior) -> Iterator[None]:
    """Ctrl-C during the chain only sets ``post.interrupted``; :func:`_advance` raises it after
    the step. Raised where the signal lands it could pass through emcee's wrapper of the log
    probability, which prints a traceback of any exception on its way out. Only in the main
    thread and over Python's own handler (a handler someone else set, or SIG_IGN, is kept)."""
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield
        return

    def hold(signum: int, frame: object) -> None:
        post.interrupted = True

    previous = signal.signal(signal.SIGINT, hold)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _noise_problem(problem: Problem, x: FloatArray, noise: str, rng: np.random.Generator,
                   budget_s: float) -> tuple[NoiseModel, Problem, FloatArray]:
    """The noise model, and the problem under its weights with the optimum polished there.

    Under heteroscedastic noise the likelihood's mode is the weighted least-squares optimum,
    which differs from the metric's (equal-weight) optimum by up to a few standard deviations:
    a local polish from x (the search's final stage, :func:`brdfdb.fit.optimize.search_shape`)
    finds it, so that the Laplace start and the emulator box are centred where the posterior is.
    The linear parameters are re-solved at x's shape first (one evaluation); the polish runs
    only if its evaluations, timed by that one, fit in ``budget_s``.
    """
    model, wp, x_w, _ = weighted_optimum(problem, x, noise, rng, budget_s)
    return model, wp, x_w


def weighted_optimum(problem: Problem, x: FloatArray, noise: str, rng: np.random.Generator,
                     budget_s: float = np.inf) -> tuple[NoiseModel, Problem, FloatArray, bool]:
    """One reweighting step of feasible weighted least squares from x: (the noise model fitted
    at x, the problem under its weights, its optimum, whether that is the weighted optimum:
    polished, or closed form). Under additive noise the problem and x come back unchanged."""
    model, shape = fit_noise(problem, x, noise, rng)
    if shape is None:
        return model, problem, x, False
    wp = Problem(problem.model, problem.data.reweighted(shape), problem.metric,
                 use_form=problem.form is not None)
    t = time.perf_counter()
    if problem.metric.quadratic:
        wp.projected(x[wp.searched])
        evals = POLISH_EVALS_PER_DIM * len(wp.searched) + 10
    else:
        wp.full_error(x)
        evals = POLISH_EVALS_PER_PARAM * wp.layout.size
    polish = bool(wp.searched) and evals * (time.perf_counter() - t) <= budget_s
    if polish:
        if problem.metric.quadratic:
            lo, hi = wp.layout.search_bounds(wp.searched)
            u0 = np.clip(wp.layout.to_search(wp.best_x)[wp.searched], lo, hi)
            search_shape(wp, parse_optimizer(None), u0=u0, polish_only=True)
        else:
            polish_all(wp, wp.best_x, evals)
    ok = bool(np.isfinite(wp.best) and wp.best < BAD_ERROR)
    # with no shape searched the linear re-solve is the weighted optimum itself
    return model, wp, (wp.best_x.copy() if ok else x), ok and (polish or not wp.searched)


def _laplace_only(problem: Problem, result: FitResult, post: Posterior, mu: FloatArray, cov: FloatArray,
                  how: str, noise: NoiseModel, step_s: float, max_time_s: float, seconds: float) -> None:
    """Percentiles of the Laplace (normal) approximation, when not even one step fits the limit.

    The approximation is the sampler's own start (:func:`laplace_covariance`), normal in the
    search coordinates; percentiles map through the monotone coordinate change exactly.
    """
    from scipy.stats import norm

    z = norm.ppf(np.array(PERCENTILES) / 100.0)
    u = mu[None, :] + z[:, None] * np.sqrt(np.diag(cov))[None, :]
    u[:, :-1] = np.clip(u[:, :-1], post.lo, post.hi)
    pct = np.column_stack([post.natural(u), 10.0 ** u[:, -1]])
    for i, est in enumerate(result.estimates):
        est.percentiles = {f"{q:g}": float(pct[k, i]) for k, q in enumerate(PERCENTILES)}
        est.tau = est.ess = None
    result.mcmc = {"walkers": 0, "steps": 0, "kept_steps": 0, "converged": False, "likelihood": how,
                   "method": "laplace", "exact_evaluations": post.n_exact, "time_s": seconds,
                   "stopped_by": "time limit", "max_time_s": max_time_s,
                   "step_s_estimate": step_s}
    result.chain = None
    result.uncertainty_time_s = seconds
    _noise_summary(result, noise, post, pct[:, -1])
    result.warnings.append(mcmc_laplace(step_s, MIN_CHAIN_STEPS, max_time_s))


def _noise_summary(result: FitResult, noise: NoiseModel, post: Posterior, s: FloatArray) -> None:
    """The noise model and the posterior percentiles of a and b in the mcmc summary.

    ``s`` are draws (or percentiles) of the sampled sigma, which scales every entry's standard
    deviation by one factor (the ratio a / b is held at its maximum-likelihood value): a and b
    are sigma times fixed constants, so their percentiles are sigma's, scaled.
    """
    rec = noise.summary()
    if noise.kind == "mixed":
        # sigma^2 = s^2 / K with K the weighted mean of the inverse-variance shape (likelihood.py)
        k = post.noise_mean_shape
        scale = s * np.sqrt(k)
        a, b = scale * 10.0**noise.log10_ratio, scale / noise.g_rms
    else:
        a, b = s, np.zeros_like(s)
    rec["a_percentiles"] = {f"{q:g}": float(v) for q, v in zip(PERCENTILES, np.percentile(a, PERCENTILES),
                                                                strict=True)}
    rec["b_percentiles"] = {f"{q:g}": float(v) for q, v in zip(PERCENTILES, np.percentile(b, PERCENTILES),
                                                                strict=True)}
    assert result.mcmc is not None
    result.mcmc["noise"] = rec
    result.mcmc["noise_sigma"] = rec["a_percentiles"]


def _long_enough(chain: FloatArray, burn: int, tau: FloatArray, nw: int) -> bool:
    kept = chain.shape[0] - burn
    return bool(kept >= TAU_MULTIPLE * tau.max() and nw * kept / tau.max() >= MIN_ESS)


def _raise_if_interrupted(post: Posterior) -> None:
    if post.interrupted:
        raise KeyboardInterrupt


def _burn_and_tau(chain: FloatArray, tau_prev: FloatArray | None) -> tuple[int, FloatArray, np.ndarray]:
    """Burn-in BURN_TAUS tau (at most half the chain), and tau and the frozen flags of the rest.

    tau comes from the previous check (first check: from a first estimate on the last 4/5). It is
    estimated from ``TAU_WALKERS`` evenly spaced walkers (all when fewer): the walker average of
    the autocorrelation only loses variance with fewer walkers, and the FFTs cost walkers x
    dimensions x steps (hundreds of walkers in a 31-band fit). Frozen flags use every walker.
    """
    sub = chain
    if chain.shape[1] > TAU_WALKERS:
        sub = chain[:, np.linspace(0, chain.shape[1] - 1, TAU_WALKERS).astype(int)]
    half = chain.shape[0] // 2
    if tau_prev is None:
        tau_prev = integrated_time(sub[min(max(BURN_MIN, chain.shape[0] // 5), half):])[0]
    burn = int(min(max(BURN_MIN, BURN_TAUS * tau_prev.max()), half))
    tau, stuck = integrated_time(sub[burn:])
    frozen = np.any(np.ptp(chain[burn:], axis=0) == 0.0, axis=0)
    return burn, np.where(frozen, float(chain.shape[0] - burn), tau), stuck | frozen


def _summarise(problem: Problem, result: FitResult, post: Posterior, sampler: emcee.EnsembleSampler,
               burn: int, tau: FloatArray, stuck: np.ndarray, how: str, seconds: float,
               adapt_steps: int) -> None:
    chain = sampler.get_chain(discard=burn)  # (steps, walkers, P+1) sampler coordinates
    steps, nw, _ = chain.shape
    flat = chain.reshape(-1, chain.shape[-1])
    natural = np.column_stack([post.natural(flat), 10.0 ** flat[:, -1]])
    pct = np.percentile(natural, PERCENTILES, axis=0)  # (5, P+1)
    ess = nw * steps / tau
    for i, est in enumerate(result.estimates):
        est.percentiles = {f"{q:g}": float(pct[k, i]) for k, q in enumerate(PERCENTILES)}
        est.tau, est.ess = float(tau[i]), float(ess[i])
    acceptance = float(np.mean(sampler.acceptance_fraction))
    converged = steps >= TAU_MULTIPLE * tau.max() and not stuck.any()
    result.mcmc = {
        "walkers": nw, "steps": int(adapt_steps + sampler.iteration), "adapt_steps": adapt_steps,
        "burn_in": adapt_steps + burn, "kept_steps": steps,
        "acceptance": acceptance, "tau_max": float(tau.max()), "ess_min": float(ess.min()),
        "converged": bool(converged), "likelihood": how, "exact_evaluations": post.n_exact,
        "noise_sigma": {f"{q:g}": float(pct[k, -1]) for k, q in enumerate(PERCENTILES)},
        "tau_sigma": float(tau[-1]), "moves": f"independence t({T_DOF:g}) + stretch ({STRETCH_SHARE:g})",
        "time_s": seconds,
    }
    result.chain = natural.reshape(steps, nw, -1).astype(np.float32)
    result.uncertainty_time_s = seconds
    labels = [*problem.layout.labels, "sigma"]
    frozen = [labels[i] for i in np.flatnonzero(stuck)]
    if frozen:
        still = int(np.sum(np.all(np.ptp(chain, axis=0) == 0.0, axis=1)))
        result.warnings.append(mcmc_frozen(frozen, still, nw))
    if not converged:
        result.warnings.append(mcmc_short(steps, TAU_MULTIPLE, float(tau.max())))
    if acceptance < LOW_ACCEPTANCE:
        result.warnings.append(mcmc_low_acceptance(acceptance))


# -- the warnings raised here: each code's plain words, and the function that builds it ---------

_K = WarningKind
register(
    _K("mcmc-frozen",
       "The uncertainty sampler's walkers did not move along {labels}: there are no intervals for "
       "these parameters.",
       "Read the best-fit values only; the posterior of {labels} is degenerate (often a parameter "
       "against a bound or with no effect; see the other warnings)."),
    _K("mcmc-time-limit",
       "The uncertainty sampler stopped at its {max_time_s:g} s time limit after {steps} steps: the "
       "chain may be too short a sample to trust (see the chain-length warning).",
       "Rerun with a longer limit (brdfdb fit NAME --refit --mcmc-time 60), or fit fewer parameters "
       "(--bands 550)."),
    _K("mcmc-laplace",
       "One step of the uncertainty sampler would take about {step_s:.2g} s, too long for "
       "{min_steps} steps in the {max_time_s:g} s time limit: the intervals are the Laplace (normal) "
       "approximation at the optimum, not sampled.",
       "Treat the intervals as approximate, or rerun with a longer limit (brdfdb fit NAME --refit "
       "--mcmc-time 600) or on a coarser grid (an RGL file: ingest it with --grid merl)."),
    _K("mcmc-short",
       "The uncertainty sampler's chain ({steps} steps) is shorter than {multiple:g} "
       "autocorrelation times (tau = {tau:.3g} steps): the intervals are approximate.",
       "Treat the intervals as rough, or rerun with a longer chain (brdfdb fit NAME --refit "
       "--mcmc-steps 20000 --mcmc-time 120); fewer parameters converge faster (--bands 550)."),
    _K("mcmc-low-acceptance",
       "The uncertainty sampler accepted only {acceptance:.0%} of its moves: the posterior is far "
       "from normal or badly scaled, and the intervals are rough.",
       "Treat the intervals as rough; look for parameters at a bound or undetermined."),
)


def mcmc_time_limit(max_time_s: float, steps: int) -> FitWarning:
    return FitWarning("mcmc-time-limit", {"max_time_s": max_time_s, "steps": steps},
                      f"MCMC stopped by its {max_time_s:g} s time limit after {steps} steps: intervals "
                      "may be too short a sample to trust (see the chain-length warning)")


def mcmc_laplace(step_s: float, min_steps: int, max_time_s: float) -> FitWarning:
    return FitWarning("mcmc-laplace", {"step_s": step_s, "min_steps": min_steps, "max_time_s": max_time_s},
                      f"MCMC not run: one step of the chain would take about {step_s:.2g} s, too long "
                      f"for {min_steps} steps in the {max_time_s:g} s time limit; intervals are the "
                      "Laplace (normal) approximation at the optimum, not sampled")


def mcmc_frozen(labels: list[str], still: int, walkers: int) -> FitWarning:
    return FitWarning("mcmc-frozen", {"labels": labels, "still": still, "walkers": walkers},
                      f"MCMC: {', '.join(labels)} did not move in some walkers' kept chain "
                      f"({still} of {walkers} walkers never moved at all): intervals not sampled")


def mcmc_short(steps: int, multiple: float, tau: float) -> FitWarning:
    return FitWarning("mcmc-short", {"steps": steps, "multiple": multiple, "tau": tau},
                      f"MCMC chain of {steps} steps is shorter than {multiple:g} tau "
                      f"(tau = {tau:.3g} steps): intervals are approximate")


def mcmc_low_acceptance(acceptance: float) -> FitWarning:
    return FitWarning("mcmc-low-acceptance", {"acceptance": acceptance},
                      f"MCMC acceptance fraction {acceptance:.2f} is low: the posterior is "
                      "far from normal or badly scaled")
