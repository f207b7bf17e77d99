"""Simulated acquisition: plan -> "measure" -> refit, against random and regular-grid designs.

A :class:`Truth` gives the value at any candidate pair (a known model with parameters, or a
real measurement at its own directions) and a noise level; each strategy starts from the same
8 pairs and grows to each count in ``COUNTS``: ``planned`` chooses the increment from the
current fit's posterior (:func:`brdfdb.plan.planner.plan`; ``planned-render`` under the render
objective), ``random`` adds uniformly random
candidates (nested sets), ``grid`` takes the candidates nearest a regular theta_i x theta_o x
phi grid of that count. At each count the fit's error is its metric error on *all* the data
(every candidate measured), next to the error of the fit to all data; a strategy "needs" the
smallest count from which its error stays within ``TARGET`` times that.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from brdfdb.evaluation.data import prepare_data
from brdfdb.evaluation.metrics import get_metric, metric_error
from brdfdb.fit import FitOptions, fit
from brdfdb.fit.result import FitResult
from brdfdb.geometry import angles_to_directions
from brdfdb.measurement import Channels, Measurement, SourceInfo
from brdfdb.plan.candidates import Candidates
from brdfdb.plan.planner import plan
from brdfdb.plan.posterior import read_posterior
from brdfdb.safemath import FloatArray

COUNTS = (8, 12, 16, 24, 32, 48, 64, 96, 128)
#: ``planned`` uses the default objective (params), ``planned-render`` the render objective.
STRATEGIES = ("planned", "planned-render", "random", "grid")
#: "Within 1.1x of the error of the fit to all data" (the issue's criterion).
TARGET = 1.1
#: The sampler's time limit per refit (s): small data converges in well under a second.
MCMC_TIME_S = 1.5


@dataclass
class Truth:
    """Values at candidate rows (``values(rows) -> (n, C)`` without noise), a noise function
    (``noisy(f, cos_i, rng)``), the candidates and channels."""

    name: str
    candidates: Candidates
    channels: Channels
    values: Callable[[np.ndarray], FloatArray]
    noisy: Callable[[FloatArray, FloatArray, np.random.Generator], FloatArray]
    params: dict[str, float] | None = None  # known parameters (synthetic truth), for coverage


@dataclass
class Run:
    """One strategy's curve: the fit's error on all data, truth coverage and planning times."""

    strategy: str
    counts: list[int] = field(default_factory=list)
    errors: list[float] = field(default_factory=list)
    coverage: list[float | None] = field(default_factory=list)
    plan_s: list[float] = field(default_factory=list)

    def needed(self, target: float) -> int | None:
        """Smallest count from which the error stays at or below ``target`` (None: never)."""
        ok = [e <= target for e in self.errors]
        for k in range(len(ok)):
            if all(ok[k:]):
                return self.counts[k]
        return None


def model_truth(name: str, model, params: dict, candidates: Candidates, sigma: float, rel: float,
                channels: Channels) -> Truth:
    """A known model as the truth; noise sigma on f cos(theta_i) plus ``rel`` f (the fitter's
    ``mixed`` noise model, :mod:`brdfdb.fit.synthetic`)."""
    wi, wo = candidates.directions()
    f_all = model.eval(params, wi, wo)

    def noisy(f: FloatArray, cos_i: FloatArray, rng: np.random.Generator) -> FloatArray:
        return f + sigma * rng.standard_normal(f.shape) / np.maximum(cos_i, 1e-3)[:, None] \
            + rel * f * rng.standard_normal(f.shape)

    flat = {k: float(np.atleast_1d(v)[0]) for k, v in params.items()}
    return Truth(name, candidates, channels, lambda rows: f_all[rows], noisy, flat)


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


def simulate(truth: Truth, model: str, rng: np.random.Generator, counts: tuple[int, ...] = COUNTS,
             strategies: tuple[str, ...] = STRATEGIES) -> tuple[float, list[Run]]:
    """(error of the fit to all data, one Run per strategy)."""
    everything = all_data(truth, rng)
    ref = prepare_data(everything, _bands(truth))
    e_all = _fit(everything, model, truth, uncertainty=False).error
    start = rng.choice(truth.candidates.n, counts[0], replace=False)
    return e_all, [_run(truth, model, s, start, counts, everything, ref, np.random.default_rng(
        int(rng.integers(2**31)))) for s in strategies]


def _run(truth: Truth, model: str, strategy: str, start: np.ndarray, counts: tuple[int, ...],
         everything: Measurement, ref, rng: np.random.Generator) -> Run:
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
        r = _fit(measurement(truth, np.array(rows), y), model, truth, uncertainty=True)
        run.counts.append(n)
        run.errors.append(_error_on(r, model, ref))
        run.coverage.append(coverage(r, truth.params))
    return run


def _next_rows(truth: Truth, strategy: str, r: FitResult | None, current: Measurement, rows: list[int],
               k: int, order: np.ndarray, run: Run) -> list[int]:
    taken = set(rows)
    if strategy == "random" or r is None or r.chain is None:
        return [int(i) for i in order if int(i) not in taken][:k]
    rec = {**r.to_record().to_json(), "id": None}
    post = read_posterior(truth.name, rec, r.arrays(), prepare_data(current, _bands(truth)).scales())
    free = np.array([i for i in range(truth.candidates.n) if i not in taken])
    t = time.perf_counter()
    p = plan(post, truth.candidates.take(free), k, "render" if strategy == "planned-render" else "params")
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


def _fit(m: Measurement, model: str, truth: Truth, uncertainty: bool) -> FitResult:
    return fit(m, model, FitOptions(bands=_bands(truth), uncertainty=uncertainty, seed=0,
                                    max_time_s=MCMC_TIME_S))


def _error_on(r: FitResult, model: str, ref) -> float:
    """The fit's metric error on all data (``ref``: the prepared all-data FitData)."""
    from brdfdb.models import get_model

    f = get_model(model).eval(r.params, ref.wi, ref.wo)
    metric = get_metric(r.metric)
    return metric_error(metric, f, ref.y, ref.cos_i, ref.w_valid, ref.scales())


def coverage(r: FitResult, truth: dict[str, float] | None) -> float | None:
    """Share of the parameters whose 95% interval holds the true value (None: truth unknown)."""
    if truth is None or r.mcmc is None:
        return None
    inside = [e.percentiles["2.5"] <= truth[e.name] <= e.percentiles["97.5"] for e in r.estimates
              if e.percentiles and e.name in truth]
    return float(np.mean(inside)) if inside else None
