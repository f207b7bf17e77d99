"""Simulated acquisition: plan -> "measure" -> refit, against random and regular-grid designs.

A :class:`Truth` gives the value at any candidate pair (a known model with parameters, or a
real measurement at its own directions) and a noise level; each strategy starts from the same
8 pairs and grows to each count in ``COUNTS``: ``planned`` chooses the increment from the
current fit's posterior (:func:`brdfdb.plan.planner.plan`; ``planned-render`` and
``planned-error`` under those objectives), ``random`` adds uniformly random candidates (nested
sets), ``grid`` takes the candidates nearest a regular theta_i x theta_o x phi grid of that
count. Every strategy is refitted the same way (the fitter with its posterior; a simulated
instrument's noise is of the mixed form, and every refit is told so, ``--noise mixed``, as a lab
that knows its instrument would; a measured truth's refits choose, ``auto``) and scored the same
way.

Each refit is scored two ways (``ESTIMATES``) on two measures (``SCORES``), all recorded:

* ``optimum`` (the headline): the fit's reported parameters, what ``brdfdb fit`` hands out;
  told that the noise is mixed, the fitter reports the optimum weighted by its fitted noise
  model (the likelihood's mode, :func:`brdfdb.fit.uncertainty.weighted_optimum`), the estimate
  whose posterior the planner shrinks; ``median``: the posterior median of each parameter;
* ``expected``: the metric's error against a new measurement of every candidate, in expectation,
  E^2 = mean over all candidates of (phi(f_fit) - phi(f_true))^2 + the noise variance of phi(f)
  (known truths only; the noise term is the same for every fit); ``in-sample``: the error against
  the one noisy measurement of every candidate that the all-data fit was fitted to (that fit has
  seen its noise: the truth itself scores above it). A measured truth has no noise-free values:
  both measures are then its in-sample error against the measured values.

The reference is the fit to all data (every candidate measured), estimated and scored the same
way; a strategy "needs" the smallest count from which its error stays within ``TARGET`` times
that. Each refit also records whether its search ended above the reference parameters' error on
its own data (a search that missed the optimum, not a design that missed information).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from brdfdb.errors import BrdfdbError
from brdfdb.evaluation.data import FitData, prepare_data
from brdfdb.evaluation.metrics import get_metric, metric_error
from brdfdb.fit import FitOptions, fit
from brdfdb.fit.layout import Layout
from brdfdb.fit.objective import Problem
from brdfdb.fit.result import FitResult
from brdfdb.fit.uncertainty import weighted_optimum
from brdfdb.geometry import angles_to_directions
from brdfdb.measurement import Channels, Measurement, SourceInfo
from brdfdb.models import get_model
from brdfdb.plan.candidates import Candidates
from brdfdb.plan.planner import plan
from brdfdb.plan.posterior import read_posterior
from brdfdb.safemath import FloatArray

COUNTS = (8, 12, 16, 24, 32, 48, 64, 96, 128)
#: ``planned`` uses the default objective (params), ``planned-<objective>`` the others.
STRATEGIES = ("planned", "planned-render", "planned-error", "random", "grid")
#: "Within 1.1x of the error of the fit to all data" (the issue's criterion).
TARGET = 1.1
#: The sampler's time limit per refit (s): small data converges in well under a second.
MCMC_TIME_S = 1.5
#: How a refit becomes parameters, and how they are scored (the module docstring); the first of
#: each is the benchmark's headline, the others are printed beside it.
ESTIMATES = ("optimum", "median")
SCORES = ("expected", "in-sample")
#: The headline: the refit's reported optimum (what ``brdfdb fit`` hands out), expected error.
PRIMARY = ("optimum", "expected")
#: Relative margin by which a refit's own error may exceed the reference parameters' on the
#: same samples before its search counts as having missed the optimum (round-off of the sums).
SEARCH_MISS_REL = 1e-6

Key = tuple[str, str]


@dataclass
class Truth:
    """Values at candidate rows (``values(rows) -> (n, C)`` without noise), a noise function
    (``noisy(f, cos_i, rng)``), its variance (``noise_var(f, cos_i)``, None for a measured truth),
    the candidates and channels."""

    name: str
    candidates: Candidates
    channels: Channels
    values: Callable[[np.ndarray], FloatArray]
    noisy: Callable[[FloatArray, FloatArray, np.random.Generator], FloatArray]
    params: dict[str, float] | None = None  # known parameters (synthetic truth), for coverage
    noise_var: Callable[[FloatArray, FloatArray], FloatArray] | None = None
    model_params: dict | None = None  # the truth's parameters as its model takes them
    #: The refits' noise model (FitOptions.noise): a simulated instrument's is known.
    noise: str = "auto"


@dataclass
class Run:
    """One strategy's curves: the error of each (estimate, score) at each count, truth coverage,
    whether each refit's search missed the optimum, and the planning times."""

    strategy: str
    counts: list[int] = field(default_factory=list)
    curves: dict[Key, list[float]] = field(default_factory=dict)
    coverage: list[float | None] = field(default_factory=list)
    search_missed: list[bool] = field(default_factory=list)
    plan_s: list[float] = field(default_factory=list)

    @property
    def errors(self) -> list[float]:
        return self.curves.get(PRIMARY, [])

    def needed(self, target: float, key: Key = PRIMARY) -> int | None:
        """Smallest count from which the error stays at or below ``target`` (None: never)."""
        ok = [e <= target for e in self.curves.get(key, [])]
        for k in range(len(ok)):
            if all(ok[k:]):
                return self.counts[k]
        return None


@dataclass
class Simulation:
    """One repeat: the all-data fit's error per (estimate, score), and one Run per strategy."""

    reference: dict[Key, float]
    runs: list[Run]

    def run(self, strategy: str) -> Run:
        return next(r for r in self.runs if r.strategy == strategy)

    def ratio(self, strategy: str, key: Key = PRIMARY) -> FloatArray:
        """The strategy's errors over the all-data fit's, at each count."""
        return np.array(self.run(strategy).curves[key]) / self.reference[key]


def model_truth(name: str, model, params: dict, candidates: Candidates, sigma: float, rel: float,
                channels: Channels) -> Truth:
    """A known model as the truth; noise sigma on f cos(theta_i) plus ``rel`` f (the fitter's
    ``mixed`` noise model, :mod:`brdfdb.fit.synthetic`)."""
    wi, wo = candidates.directions()
    f_all = model.eval(params, wi, wo)

    def sd_of(f: FloatArray, cos_i: FloatArray) -> tuple[FloatArray, FloatArray]:
        return sigma / np.maximum(cos_i, 1e-3)[:, None], rel * f

    def noisy(f: FloatArray, cos_i: FloatArray, rng: np.random.Generator) -> FloatArray:
        a, b = sd_of(f, cos_i)
        return f + a * rng.standard_normal(f.shape) + b * rng.standard_normal(f.shape)

    def noise_var(f: FloatArray, cos_i: FloatArray) -> FloatArray:
        a, b = sd_of(f, cos_i)
        return a * a + b * b

    flat = {k: float(np.atleast_1d(v)[0]) for k, v in params.items()}
    return Truth(name, candidates, channels, lambda rows: f_all[rows], noisy, flat, noise_var, dict(params),
                 noise="mixed")


def measured_truth(m: Measurement) -> Truth:
    """A real measurement at its own directions: the measured values are the truth *and* carry the
    instrument's own noise, so none is added."""
    keep = np.flatnonzero(m.valid.all(axis=1))
    cand = Candidates(m.angles[keep], f"{m.name}'s measured directions")
    vals = m.values[keep]
    return Truth(m.name, cand, m.channels, lambda rows: vals[rows], lambda f, c, rng: f, None)


def measurement(truth: Truth, rows: np.ndarray, y: FloatArray) -> Measurement:
    return Measurement(name=truth.name, angles=truth.candidates.angles[rows], values=y,
                       valid=np.isfinite(y), channels=truth.channels,
                       source=SourceInfo(file_name=f"{truth.name} (simulated)", format="simulated"))


def all_data(truth: Truth, rng: np.random.Generator) -> Measurement:
    rows = np.arange(truth.candidates.n)
    wi, _ = angles_to_directions(truth.candidates.angles)
    return measurement(truth, rows, truth.noisy(truth.values(rows), wi[:, 2], rng))


class Scorer:
    """Every (estimate, score) error of a fit, on all candidates (see the module docstring)."""

    def __init__(self, truth: Truth, model: str, everything: Measurement) -> None:
        self.truth = truth
        self.model = get_model(model)
        self.ref = prepare_data(everything, _bands(truth))
        self.f_true = truth.values(np.arange(truth.candidates.n))
        self.noise_var = None if truth.noise_var is None else truth.noise_var(self.f_true, self.ref.cos_i)

    def estimate(self, r: FitResult, how: str) -> dict:
        """The parameters of ``r`` as the model takes them: its optimum, or its posterior median
        (the optimum when the fit has no posterior)."""
        if how == "optimum" or r.mcmc is None or any(not e.percentiles for e in r.estimates):
            return r.params
        layout = Layout(self.model, tuple(r.channels))
        return layout.to_params(np.array([e.percentiles["50"] for e in r.estimates]))

    def errors(self, r: FitResult) -> dict[Key, float]:
        out = {}
        for how in ESTIMATES:
            f = self.model.eval(self.estimate(r, how), self.ref.wi, self.ref.wo)
            out[how, "in-sample"] = self.in_sample(f, r.metric)
            out[how, "expected"] = self.expected(f, r.metric)
        return out

    def in_sample(self, f: FloatArray, metric: str) -> float:
        ref = self.ref
        return metric_error(get_metric(metric), f, ref.y, ref.cos_i, ref.w_valid, ref.scales())

    def expected(self, f: FloatArray, metric: str) -> float:
        """sqrt(E_fit^2 + noise): the error against a new measurement of every candidate, in
        expectation, for a metric linear in f (the noise variance of phi(f) is phi'^2 var f)."""
        m = get_metric(metric)
        if self.noise_var is None:
            return self.in_sample(f, metric)
        if not m.quadratic:
            raise BrdfdbError(f"the expected error needs a metric linear in f (l2, rel), not {metric}")
        ref = self.ref
        e2 = metric_error(m, f, self.f_true, ref.cos_i, ref.w_valid, ref.scales()) ** 2
        slope = m.slope(self.f_true, ref.cos_i, ref.scales())
        noise = _weighted_mean(slope**2 * self.noise_var, ref.w_valid)
        return float(np.sqrt(e2 + noise))


def _weighted_mean(x: FloatArray, w: FloatArray) -> float:
    return float(np.sum(w * x) / max(float(np.sum(w)), 1e-300))


def simulate(truth: Truth, model: str, rng: np.random.Generator, counts: tuple[int, ...] = COUNTS,
             strategies: tuple[str, ...] = STRATEGIES) -> Simulation:
    """The all-data fit's errors and one Run per strategy."""
    everything = all_data(truth, rng)
    scorer = Scorer(truth, model, everything)
    reference = _fit(everything, model, truth)
    start = rng.choice(truth.candidates.n, counts[0], replace=False)
    runs = [_run(truth, model, s, start, counts, everything, scorer, reference,
                 np.random.default_rng(int(rng.integers(2**31)))) for s in strategies]
    return Simulation(scorer.errors(reference), runs)


def _run(truth: Truth, model: str, strategy: str, start: np.ndarray, counts: tuple[int, ...],
         everything: Measurement, scorer: Scorer, reference: FitResult, rng: np.random.Generator) -> Run:
    run = Run(strategy)
    rows = list(start)
    y = everything.values[rows]  # the same measured values for every strategy's first pairs
    order = rng.permutation(truth.candidates.n)
    r = None
    for n in counts:
        if strategy == "grid":
            rows = list(grid_rows(truth.candidates, n))
            y = everything.values[rows]
        elif len(rows) < n:
            new = _next_rows(truth, strategy, r, measurement(truth, np.array(rows), y), rows, n - len(rows),
                             order, run)
            rows += new
            y = np.vstack([y, everything.values[new]])
        m = measurement(truth, np.array(rows), y)
        r = _fit(m, model, truth)
        run.counts.append(n)
        for key, e in scorer.errors(r).items():
            run.curves.setdefault(key, []).append(e)
        run.coverage.append(coverage(r, truth.params))
        run.search_missed.append(search_missed(r, m, truth, reference))
    return run


def search_missed(r: FitResult, m: Measurement, truth: Truth, reference: FitResult) -> bool:
    """Whether the refit's own objective at its optimum exceeds that of better-known parameters on
    the same samples (the truth's when known, else the all-data fit's): its search ended away from
    the optimum. A refit told the noise is mixed minimises the error weighted by the noise model
    fitted at its equal-weight optimum (:func:`brdfdb.fit.uncertainty.weighted_optimum`): that
    objective is rebuilt here, from the equal-weight optimum found again the fitter's way."""
    data = prepare_data(m, _bands(truth))
    model = get_model(r.model)
    problem = Problem(model, data, get_metric(r.metric))
    if truth.noise == "mixed":
        plain = fit(data, model, FitOptions(uncertainty=False, seed=0, noise="additive", metric=r.metric))
        _, problem, _, _ = weighted_optimum(problem, _vector(plain), "mixed", np.random.default_rng(0))
    known = truth.model_params if truth.model_params is not None else reference.params
    e_known = _objective(problem, model.eval(known, data.wi, data.wo))
    e_fit = _objective(problem, model.eval(r.params, data.wi, data.wo))
    return bool(e_fit > e_known * (1.0 + SEARCH_MISS_REL))


def _vector(r: FitResult) -> FloatArray:
    return np.array([e.value for e in r.estimates])


def _objective(problem: Problem, f: FloatArray) -> float:
    """The problem's (possibly noise-weighted) metric error of model values f."""
    d = problem.data
    return metric_error(problem.metric, f, d.y, d.cos_i, d.w_valid, problem.scales)


def _next_rows(truth: Truth, strategy: str, r: FitResult | None, current: Measurement, rows: list[int],
               k: int, order: np.ndarray, run: Run) -> list[int]:
    taken = set(rows)
    if strategy == "random" or r is None or r.chain is None:
        return [int(i) for i in order if int(i) not in taken][:k]
    rec = {**r.to_record().to_json(), "id": None}
    post = read_posterior(truth.name, rec, r.arrays(), prepare_data(current, _bands(truth)).scales())
    free = np.array([i for i in range(truth.candidates.n) if i not in taken])
    t = time.perf_counter()
    objective = strategy.removeprefix("planned-") if strategy != "planned" else "params"
    p = plan(post, truth.candidates.take(free), k, objective)
    run.plan_s.append(time.perf_counter() - t)
    return [int(free[i]) for i in p.rows]


def grid_rows(c: Candidates, n: int) -> np.ndarray:
    """The candidates nearest a regular theta_i x theta_o x (phi_o - phi_i) grid of about n points
    (a levels of each theta, the rest in phi), the first n distinct."""
    a = max(2, round(n ** (1 / 3)))
    b = max(1, int(np.ceil(n / a**2)))
    deg = np.degrees(c.angles)
    lim = deg[:, [0, 2]].max()
    th = np.linspace(0.0, lim, a)
    ph = np.linspace(0.0, 180.0, b) if b > 1 else np.array([180.0])
    ti, to, po = (g.ravel() for g in np.meshgrid(th, th, ph, indexing="ij"))
    dphi = np.abs((deg[:, 3] - deg[:, 1] + 180.0) % 360.0 - 180.0)
    picked: list[int] = []
    for x, y, z in zip(ti, to, po, strict=True):
        d = (deg[:, 0] - x) ** 2 + (deg[:, 2] - y) ** 2 + (0.25 * (dphi - z)) ** 2
        d[picked] = np.inf
        picked.append(int(np.argmin(d)))
    return np.array(picked[:n])


def _bands(truth: Truth) -> str | None:
    return "all" if truth.channels.kind == "spectral" else None


def _fit(m: Measurement | FitData, model: str, truth: Truth) -> FitResult:
    """The refit every strategy (and the all-data reference) gets: the fitter with its posterior."""
    return fit(m, model, FitOptions(bands=_bands(truth), uncertainty=True, seed=0, max_time_s=MCMC_TIME_S,
                                    noise=truth.noise))


def coverage(r: FitResult, truth: dict[str, float] | None) -> float | None:
    """Share of the parameters whose 95% interval holds the true value (None: truth unknown)."""
    if truth is None or r.mcmc is None:
        return None
    inside = [e.percentiles["2.5"] <= truth[e.name] <= e.percentiles["97.5"] for e in r.estimates
              if e.percentiles and e.name in truth]
    return float(np.mean(inside)) if inside else None
