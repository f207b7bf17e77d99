"""The posterior the sampler explores, vectorised over walkers.

Residuals of the metric (phi(f_fit) - phi(f), :mod:`brdfdb.evaluation.metrics`) are modelled as
independent normal with variance sigma_nc^2 / w~_nc, w~ the sample weights scaled to mean 1 over
the n valid entries. Two noise models (:func:`fit_noise`):

* ``additive``: sigma_nc = sigma, one noise/model-discrepancy scale sampled with the rest;
* ``mixed``: sigma_nc^2 = a^2 + (b g_nc)^2 with g = f phi'(f) at the best-fit model values, the
  delta-method image of a relative noise b on f (g = f cos(theta_i) under ``l2``, so b is the
  relative noise of the measured BRDF), plus an additive floor a in the metric's own units.
  Goniometric noise grows with the signal (shot noise, gain drift): equal noise everywhere
  then makes the intervals too narrow where the signal is small and too wide where it is large.

a and b are fitted by maximum likelihood at the optimum (the profile likelihood of their ratio on
a grid, the scale in closed form); ``auto`` keeps the mixed model when it raises the
log-likelihood by more than the BIC penalty of its extra parameter (Schwarz, Ann. Stat. 6(2),
1978), 0.5 ln n. Their ratio is then held fixed and the common scale is sampled: the variances
are known up to one factor, so with E the metric's error under the weights w~ / (a^2 + b^2 g^2)
(normalised), and sigma that factor,

    log L = -n/2 (E^2 / sigma^2) - n log sigma   (+ a constant),

the form of the additive model: the optimiser and the sampler read one objective (emcee's
advice, STYLE.md 5). Priors come from the Param specs: uniform within bounds, log-uniform (flat
in log10) for log-scale parameters, and log-uniform sigma over six decades around the best fit's
error (floored at ``ERROR_FLOOR_REL`` of the data's RMS: below that the error is round-off).

For quadratic metrics E^2 = sum_c (yy - 2 a.b + a'Ga) in the linear parameters a, with Gram
sums that depend on the shape parameters only (:mod:`brdfdb.fit.projection`; with a model's
LinearForm the coefficients a may be a reparameterisation, e.g. Cook-Torrance-Schlick's
(kd, ks F0, ks (1 - F0)), so its Gram sums depend on m alone). With at most
``EMULATE_MAX_DIMS`` shape parameters the Gram sums are interpolated by a tensor Chebyshev
polynomial on a box of ``BOX_SIGMAS`` Laplace standard deviations around the optimum (Trefethen,
"Approximation Theory and Approximation Practice", 2013, ch. 3-4), checked against exact sums at
random points; the walkers' log-probabilities then cost O(1) each, all at once. Walkers outside
the box, more shape parameters, a failed check, or a non-quadratic metric use exact evaluation.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from brdfdb.errors import BrdfdbError
from brdfdb.fit.objective import Problem
from brdfdb.safemath import FloatArray

#: Shape dimensions up to which the Gram sums are emulated.
EMULATE_MAX_DIMS = 2
#: Half-width of the emulator box, in Laplace standard deviations.
BOX_SIGMAS = 8.0
#: Chebyshev nodes per dimension tried in turn until the check passes.
NODE_SCHEDULE = {1: (9, 17, 33), 2: (7, 11, 17)}
#: Largest log-likelihood error of the emulator at the check points.
EMULATOR_TOL = 0.01
#: Random points of that check.
CHECK_POINTS = 8
#: Decades either side of the best-fit sigma covered by its prior.
SIGMA_PRIOR_DECADES = 3.0

#: Noise models: ``auto`` chooses between the other two by BIC.
NOISE_MODELS = ("auto", "additive", "mixed")
DEFAULT_NOISE = "auto"
#: Decades of a / (b g_rms) searched by the mixed model's profile likelihood, either side of 1:
#: from nearly pure proportional noise (a tiny floor keeps zero-signal entries finite) to nearly
#: additive.
NOISE_RATIO_DECADES = 4.0
#: Grid points of that search (a golden-section-free grid: 0.1 decade apart, ample for weights).
NOISE_RATIO_POINTS = 81
#: Entries (at most) from which the noise shape is estimated; a seeded random subset beyond.
NOISE_FIT_ENTRIES = 200_000
#: Floor of the best fit's error where sigma's prior is centred, relative to the data's RMS under
#: the metric: E^2 comes from Gram sums, yy - 2 a.b + a'Ga, which cancel to about 1e-16 of yy,
#: so an error below about 1e-8 of the data's RMS is round-off, not noise. A fit that reproduces
#: its data exactly (a few samples, all 0, and a lobe that can be switched off) would otherwise
#: centre the prior at 1e-300, where sigma^2 = 10^(2 log10 sigma) underflows to 0 and log L is
#: 0/0.
ERROR_FLOOR_REL = 1e-8


@dataclass(frozen=True)
class NoiseModel:
    """The likelihood's noise: sigma_nc^2 = a^2 + (b g_nc)^2 (``additive``: b = 0).

    ``a`` is in the metric's residual units (``l2``: sr^-1 times cos(theta_i)); ``b`` is relative
    (dimensionless). ``g_rms`` is the RMS of g over the entries used; ``log10_ratio`` the fitted
    log10(a / (b g_rms)); ``delta_loglik`` the gain of the mixed over the additive model at the
    optimum; ``chosen_by`` says whether ``auto`` picked it.
    """

    kind: str
    a: float
    b: float
    g_rms: float
    log10_ratio: float
    delta_loglik: float
    chosen_by: str

    def inverse_variance_shape(self, g: FloatArray) -> FloatArray | None:
        """1 / (10^(2 ratio) + (g / g_rms)^2) (N, C): the weights up to one factor; None if equal."""
        if self.kind == "additive":
            return None
        return 1.0 / (10.0 ** (2.0 * self.log10_ratio) + (g / self.g_rms) ** 2)

    def summary(self) -> dict[str, Any]:
        return {"model": self.kind, "chosen_by": self.chosen_by, "a": self.a, "b": self.b,
                "g_rms": self.g_rms, "log10_a_over_b_grms": self.log10_ratio,
                "delta_loglik_mixed": self.delta_loglik}


def noise_signal(problem: Problem, f: FloatArray) -> FloatArray:
    """g = f phi'(f) (N, C): a relative noise on f seen through the metric's transform."""
    d = problem.data
    return np.abs(f * problem.metric.slope(f, d.cos_i, problem.scales))


def data_rms(problem: Problem) -> float:
    """The RMS of the data under the metric, phi(y), over the entries the fit uses."""
    return float(np.sqrt(np.sum(problem.wv_norm * problem.phi_y**2)))


def best_fit_error(problem: Problem, x: FloatArray) -> float:
    """The metric's error at x, at least ``ERROR_FLOOR_REL`` of the data's RMS under the metric
    (of 1 for all-zero data, which the sampler refuses before: its sigma has no scale): the
    centre of sigma's prior."""
    rms = data_rms(problem)
    floor = ERROR_FLOOR_REL * (rms if rms > 0 and np.isfinite(rms) else 1.0)
    return max(problem.exact_error(x), floor)


def check_noise(name: str) -> str:
    """The noise model's name, or a one-line error listing the known ones."""
    if name not in NOISE_MODELS:
        raise BrdfdbError(f"unknown noise model {name!r}; choose one of {', '.join(NOISE_MODELS)}")
    return name


def fit_noise(problem: Problem, x: FloatArray, choice: str,
              rng: np.random.Generator) -> tuple[NoiseModel, FloatArray | None]:
    """Maximum-likelihood noise model at the best fit x, and its inverse-variance shape (N, C).

    ``choice`` is ``additive``, ``mixed`` or ``auto`` (mixed if its log-likelihood gain over
    additive exceeds 0.5 ln n, the BIC penalty of one more parameter).
    """
    check_noise(choice)
    d = problem.data
    f = problem.values(x)
    wv = d.w_usable(problem.metric)
    used = wv > 0
    n = int(np.count_nonzero(used))
    if f is None or n == 0:
        return NoiseModel("additive", 0.0, 0.0, 0.0, np.inf, 0.0, "no finite model values"), None
    r = problem.metric.transform(f, d.cos_i, problem.scales) - problem.phi_y
    g = noise_signal(problem, f)
    q = (wv * (n / float(wv.sum())) * r * r)[used]  # w~ r^2, w~ of mean 1 over the n entries
    h = g[used]
    if q.size > NOISE_FIT_ENTRIES:
        pick = rng.choice(q.size, NOISE_FIT_ENTRIES, replace=False)
        q, h = q[pick], h[pick]
    g_rms = float(np.sqrt(np.mean(h * h)))
    ss = float(np.mean(q))
    if not (ss > 0 and np.isfinite(ss) and g_rms > 0 and np.isfinite(g_rms)) or choice == "additive":
        why = "--noise additive" if choice == "additive" else "no signal-dependent part to fit"
        return NoiseModel("additive", float(np.sqrt(max(ss, 0.0))), 0.0, g_rms, np.inf, 0.0, why), None
    taus = np.linspace(-NOISE_RATIO_DECADES, NOISE_RATIO_DECADES, NOISE_RATIO_POINTS)
    hn = (h / g_rms) ** 2
    m = q.size
    best = (-np.inf, 0.0, 0.0)
    for tau in taus:
        v = 10.0 ** (2.0 * tau) + hn
        s2 = float(np.mean(q / v))
        ll = -0.5 * m * np.log(s2) - 0.5 * float(np.sum(np.log(v)))
        if ll > best[0]:
            best = (ll, float(tau), s2)
    ll_add = -0.5 * m * np.log(ss)
    gain, tau, s2 = best[0] - ll_add, best[1], best[2]
    if choice == "auto" and gain <= 0.5 * np.log(m):
        return NoiseModel("additive", float(np.sqrt(ss)), 0.0, g_rms, np.inf, float(gain),
                          "auto (mixed gains less than 0.5 ln n)"), None
    s = float(np.sqrt(s2))
    by = "auto (mixed gains more than 0.5 ln n)" if choice == "auto" else "--noise mixed"
    model = NoiseModel("mixed", s * 10.0**tau, s / g_rms, g_rms, tau, float(gain), by)
    return model, model.inverse_variance_shape(g)


class Posterior:
    """log p(theta | data) for sampler coordinates theta = (search coordinates..., log10 sigma)."""

    def __init__(self, problem: Problem, x_hat: FloatArray) -> None:
        self.problem = problem
        lay = problem.layout
        self.lay = lay
        self.lo, self.hi = lay.search_bounds()
        self.log = np.array([e.log for e in lay.entries], dtype=bool)
        self.n_eff = int(np.count_nonzero(problem.data.w_usable(problem.metric) > 0))
        self.noise_mean_shape = _mean_shape(problem)
        e_hat = best_fit_error(problem, x_hat)
        self.s_lo = np.log10(e_hat) - SIGMA_PRIOR_DECADES
        self.s_hi = np.log10(e_hat) + SIGMA_PRIOR_DECADES
        self.searched = np.array(problem.searched, dtype=int)  # the entries the Gram sums depend on
        self.n_coef = len(problem.coef_names)
        self.x_template = x_hat.copy()
        self.emulator: ChebyshevEmulator | None = None
        self.n_exact = 0
        self.interrupted = False

    @property
    def ndim(self) -> int:
        return self.lay.size + 1

    def natural(self, theta: FloatArray) -> FloatArray:
        """(W, P) natural-unit parameters from (W, P+1) sampler coordinates."""
        u = theta[:, :-1]
        return np.where(self.log, 10.0 ** np.where(self.log, u, 0.0), u)

    def gram_exact(self, x: FloatArray) -> FloatArray | None:
        """Flattened Gram sums (G, b, yy) at natural parameters x; None if not finite."""
        g = self.problem.gram(x)
        if g is None:
            return None
        return np.concatenate([g.G.ravel(), g.b.ravel(), g.yy.ravel()])

    def e2_from_gram(self, q: FloatArray, x: FloatArray) -> FloatArray:
        """E^2 for Gram vectors q (W, M) and natural parameters x (W, P)."""
        c = self.problem.data.n_channels
        k = self.n_coef
        G = q[:, : c * k * k].reshape(-1, c, k, k)
        b = q[:, c * k * k: c * k * k + c * k].reshape(-1, c, k)
        yy = q[:, c * k * k + c * k:].reshape(-1, c)
        a = self.problem.coefficients(x) if k else np.zeros((x.shape[0], c, 0))
        s = yy - 2.0 * np.einsum("wck,wck->wc", a, b) + np.einsum("wck,wckl,wcl->wc", a, G, a)
        return np.maximum(s, 0.0).sum(axis=1)

    def e2(self, x: FloatArray) -> FloatArray:
        """E^2 (W,) at natural parameters (W, P)."""
        if not self.problem.metric.quadratic:
            return np.array([self.problem.exact_error(xi) ** 2 for xi in x])
        q = np.full((x.shape[0], self._gram_size()), np.nan)
        inside = np.zeros(x.shape[0], dtype=bool)
        if self.emulator is not None and self.searched.size:
            us = self._search_u(x)
            inside = self.emulator.contains(us)
            if inside.any():
                q[inside] = self.emulator(us[inside])
        elif self.emulator is not None:
            q[:] = self.emulator.constant
            inside[:] = True
        for w in np.flatnonzero(~inside):
            self.n_exact += 1
            qw = self.gram_exact(x[w])
            if qw is not None:
                q[w] = qw
        out = self.e2_from_gram(np.nan_to_num(q, nan=0.0), x)
        return np.where(np.all(np.isfinite(q), axis=1), out, np.inf)

    def __call__(self, theta: FloatArray) -> FloatArray:
        """log posterior (W,) up to a constant; -inf outside the prior support, never NaN.

        A Ctrl-C inside is held back (``interrupted``; the caller re-raises it after the chunk of
        steps): emcee would otherwise print a traceback of our function to the terminal.
        """
        if self.interrupted:
            return np.full(np.atleast_2d(theta).shape[0], -np.inf)
        try:
            return self._log_prob(theta)
        except KeyboardInterrupt:
            self.interrupted = True
            return np.full(np.atleast_2d(theta).shape[0], -np.inf)

    def _log_prob(self, theta: FloatArray) -> FloatArray:
        theta = np.atleast_2d(theta)
        u, s = theta[:, :-1], theta[:, -1]
        ok = np.all((u >= self.lo) & (u <= self.hi), axis=1) & (s >= self.s_lo) & (s <= self.s_hi)
        out = np.full(theta.shape[0], -np.inf)
        if not ok.any():
            return out
        x = self.natural(theta[ok])
        e2 = self.e2(x)
        sig2 = 10.0 ** (2.0 * s[ok])
        lp = -0.5 * self.n_eff * (e2 / sig2 + np.log(sig2))
        out[ok] = np.where(np.isfinite(lp), lp, -np.inf)
        return out

    def build_emulator(self, center: FloatArray, sd: FloatArray, rng: np.random.Generator,
                       sigma: float, budget_s: float = np.inf,
                       clock: Callable[[], float] = time.perf_counter) -> str:
        """Try to emulate the Gram sums around ``center`` (search coords); returns a description.

        A node count whose exact Gram sums (timed by one of them on ``clock``) would take more
        than ``budget_s`` is not tried: the sampler's time limit covers the emulator too.
        """
        if not self.problem.metric.quadratic:
            return "exact (non-quadratic metric)"
        d = self.searched.size
        if d == 0:
            q = self.gram_exact(self.x_template)
            if q is None:
                return "exact"
            self.emulator = ChebyshevEmulator.constant_of(q)
            return "closed form (no shape parameters)"
        if d > EMULATE_MAX_DIMS:
            return "exact (more shape parameters than emulated)"
        c, half = center[self.searched], BOX_SIGMAS * sd[self.searched]
        a = np.maximum(c - half, self.lo[self.searched])
        b = np.minimum(c + half, self.hi[self.searched])
        t = clock()
        self.gram_exact(self.x_template)
        one = clock() - t
        spent = 0.0
        for nodes in NODE_SCHEDULE[d]:
            cost = (nodes**d + CHECK_POINTS) * one
            if spent + cost > budget_s:
                self.emulator = None
                return f"exact ({nodes}^{d} emulator nodes would take about {cost:.2g} s)"
            spent += cost
            emu = ChebyshevEmulator.fit(self._gram_at_search, a, b, nodes)
            if emu is None:
                return "exact (model not finite in the box)"
            self.emulator = emu
            if self._check(rng, a, b, sigma):
                return f"Chebyshev-emulated Gram sums, {nodes}^{d} nodes"
        self.emulator = None
        return "exact (emulator check failed)"

    # -- helpers ------------------------------------------------------------------------------
    def _gram_size(self) -> int:
        c, k = self.problem.data.n_channels, self.n_coef
        return c * k * k + c * k + c

    def _search_u(self, x: FloatArray) -> FloatArray:
        xs = x[:, self.searched]
        logs = self.log[self.searched]
        return np.where(logs, np.log10(np.maximum(xs, 1e-300)), xs)

    def _gram_at_search(self, us: FloatArray) -> FloatArray | None:
        x = self.x_template.copy()
        logs = self.log[self.searched]
        x[self.searched] = np.where(logs, 10.0 ** us, us)
        return self.gram_exact(x)

    def _check(self, rng: np.random.Generator, a: FloatArray, b: FloatArray, sigma: float) -> bool:
        """Emulated against exact E^2 at random box points, in units of log-likelihood."""
        assert self.emulator is not None
        us = a + (b - a) * rng.uniform(0.15, 0.85, size=(CHECK_POINTS, a.size))
        x = np.repeat(self.x_template[None], CHECK_POINTS, axis=0)
        x[:, self.searched] = np.where(self.log[self.searched], 10.0 ** us, us)
        q_emu = self.emulator(us)
        worst = 0.0
        for i in range(CHECK_POINTS):
            q = self.gram_exact(x[i])
            if q is None:
                return False
            diff = self.e2_from_gram(q_emu[i: i + 1], x[i: i + 1]) - self.e2_from_gram(q[None], x[i: i + 1])
            worst = max(worst, 0.5 * self.n_eff * abs(float(diff[0])) / sigma**2)
        return worst <= EMULATOR_TOL


def _mean_shape(problem: Problem) -> float:
    """K = sum w v k / sum w v for the noise model's inverse-variance shape k (1 when equal).

    With sigma_nc^2 = s^2 / (w~ k_nc) the log-likelihood is -n/2 E^2 / (s^2 / K) - n log s + const,
    E^2 under the normalised weights w v k: the sampled sigma is s / sqrt(K).
    """
    d = problem.data
    if d.noise_w is None:
        return 1.0
    base = d.w[:, None] * d.valid
    ok = problem.metric.usable(d.y)
    if ok is not None:
        base = base * ok
    return float(np.sum(base * d.noise_w) / max(float(np.sum(base)), 1e-300))


class ChebyshevEmulator:
    """Tensor Chebyshev interpolant of a vector function on a box (1 or 2 dimensions)."""

    def __init__(self, a: FloatArray, b: FloatArray, coeffs: FloatArray | None,
                 constant: FloatArray | None = None) -> None:
        self.a, self.b, self.coeffs, self.constant = a, b, coeffs, constant

    @classmethod
    def constant_of(cls, q: FloatArray) -> ChebyshevEmulator:
        return cls(np.zeros(0), np.zeros(0), None, q)

    @classmethod
    def fit(cls, func, a: FloatArray, b: FloatArray, n: int) -> ChebyshevEmulator | None:
        d = a.size
        t = np.cos(np.pi * (np.arange(n) + 0.5) / n)  # Chebyshev points of the first kind
        grids = np.meshgrid(*[a[i] + (b[i] - a[i]) * (t + 1) / 2 for i in range(d)], indexing="ij")
        pts = np.stack([g.ravel() for g in grids], axis=1)
        vals = []
        for p in pts:
            q = func(p)
            if q is None:
                return None
            vals.append(q)
        f = np.array(vals).reshape((n,) * d + (-1,))
        T = np.cos(np.outer(np.arange(n), np.pi * (np.arange(n) + 0.5) / n)) * (2.0 / n)
        T[0] /= 2.0
        c = f
        for axis in range(d):
            c = np.moveaxis(np.tensordot(T, c, axes=([1], [axis])), 0, axis)
        return cls(a, b, c)

    def contains(self, us: FloatArray) -> np.ndarray:
        return np.all((us >= self.a) & (us <= self.b), axis=1)

    def __call__(self, us: FloatArray) -> FloatArray:
        if self.coeffs is None:
            return np.repeat(self.constant[None], us.shape[0], axis=0)
        n = self.coeffs.shape[0]
        t = np.clip(2.0 * (us - self.a) / np.where(self.b > self.a, self.b - self.a, 1.0) - 1.0, -1.0, 1.0)
        Tk = np.cos(np.arange(n)[None, None, :] * np.arccos(t)[:, :, None])  # (W, d, n)
        if us.shape[1] == 1:
            return Tk[:, 0] @ self.coeffs
        return np.einsum("wi,wj,ijm->wm", Tk[:, 0], Tk[:, 1], self.coeffs)
