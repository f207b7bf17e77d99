"""One fit, start to end: data, search, polish, errors under every metric, checks, uncertainty."""

from __future__ import annotations

import time
from dataclasses import dataclass

import nlopt
import numpy as np

from brdfdb.defaults import MAX_THETA_DEG
from brdfdb.errors import BrdfdbError
from brdfdb.evaluation.data import (
    FitData,
    check_usable,
    prepare_data,
    value_warnings,
)
from brdfdb.evaluation.metrics import DEFAULT_METRIC, METRICS, Metric, get_metric
from brdfdb.fit.diagnostics import fit_checks, posterior_warnings
from brdfdb.fit.likelihood import DEFAULT_NOISE, check_noise
from brdfdb.fit.objective import Problem
from brdfdb.fit.optimize import (
    POLISH_FTOL_REL,
    SUBSAMPLE_ABOVE,
    SUBSAMPLE_ROWS,
    OptimizerSpec,
    importance_subsample,
    parse_optimizer,
    polish_all,
    search_shape,
)
from brdfdb.fit.result import FitResult, ParamEstimate
from brdfdb.fit.threads import single_threaded_blas
from brdfdb.measurement import Measurement
from brdfdb.models import get_model
from brdfdb.models.base import Model
from brdfdb.records.warnings import FitWarning, WarningKind, register
from brdfdb.safemath import FloatArray

#: Distinct values of a LinearForm up to which the search runs on all data (a trial then costs
#: about a millisecond); beyond, the global stage uses the importance subsample.
GROUPED_EXACT_MAX = 100_000
#: Evaluations per parameter of the all-parameter polish under a non-quadratic metric.
POLISH_EVALS_PER_PARAM = 60
#: Pairs and repeats of the model-evaluation timing behind ``ns_per_sample``.
EVAL_TIMING_ROWS = 20_000
EVAL_TIMING_REPEATS = 3


@dataclass(frozen=True)
class FitOptions:
    """How to fit; the CLI flags map one to one onto these fields."""

    metric: str = DEFAULT_METRIC
    bands: str | None = None  # None: colour channels; "all"; "550" or "450,550,650"
    max_theta_deg: float = MAX_THETA_DEG
    weighting: str = "auto"
    optimizer: str | None = None  # "GLOBAL+LOCAL", e.g. "direct+bobyqa"; None: default
    seed: int = 0
    uncertainty: bool = True
    subsample: bool = True  # subsample the global stage of large data sets
    linear_form: bool = True  # use the model's LinearForm (grouped, reparameterised) when it has one
    walkers: int | None = None  # emcee settings, None: defaults of brdfdb.fit.uncertainty
    max_steps: int | None = None
    max_time_s: float | None = None  # the sampler's time limit per fit, None: its default
    noise: str = DEFAULT_NOISE  # the posterior's noise model: auto, additive, mixed (fit.likelihood)


def fit(measurement: Measurement | FitData, model: Model | str,
        options: FitOptions | None = None) -> FitResult:
    """Fit ``model`` to a measurement (or prepared FitData) and return the result.

    ``wall_time_s`` times the fit itself: search, polish, errors and checks, from prepared data
    (preparing a Measurement, e.g. its spectral-to-RGB conversion, is timed as ``prepare_s``).
    """
    opts = options or FitOptions()
    model = get_model(model) if isinstance(model, str) else model
    metric = get_metric(opts.metric)
    spec = parse_optimizer(opts.optimizer)
    check_noise(opts.noise)
    t_prep = time.perf_counter()
    data = measurement if isinstance(measurement, FitData) else prepare_data(
        measurement, opts.bands, opts.max_theta_deg, opts.weighting)
    prepare_s = time.perf_counter() - t_prep
    check_usable(data, metric)
    with single_threaded_blas():
        result = _fit(data, model, metric, spec, opts)
    result.prepare_s = prepare_s
    return result


def _fit(data: FitData, model: Model, metric: Metric, spec: OptimizerSpec, opts: FitOptions) -> FitResult:
    t0 = time.perf_counter()
    nlopt.srand(int(opts.seed))
    rng = np.random.default_rng(opts.seed)
    problem = Problem(model, data, metric, use_form=opts.linear_form)
    problem.t0 = t0
    sub_evals, stages = _search(problem, spec, rng, opts.subsample)
    x = problem.best_x.copy()
    if not metric.quadratic and problem.layout.size:
        polish_all(problem, x, POLISH_EVALS_PER_PARAM * problem.layout.size)
        x = problem.best_x.copy()
        stages.append(f"LN_BOBYQA all parameters under {metric.name}")
    if opts.noise == "mixed" and problem.layout.size:
        x = _noise_weighted(problem, x, opts.seed, stages)
    errors = problem.all_errors(x, METRICS)
    cond, warnings = fit_checks(problem, _diagnostic_problem(problem, rng), x, errors[metric.name])
    if any(w.code == "not-finite" for w in warnings):  # a failure, never saved as a fit
        raise BrdfdbError(f"{data.name}: {model.key}: the model is not finite anywhere the search went "
                          f"(error {errors[metric.name]:.3g}): no usable fit")
    warnings += value_warnings(data, metric)
    wall = time.perf_counter() - t0
    result = FitResult(
        material=data.name, model=model.key, metric=metric.name, optimizer=spec.label, seed=int(opts.seed),
        channels=data.channels, bands=data.bands_nm, params=_model_params(problem, x),
        estimates=_estimates(problem, x), error=errors[metric.name], errors=errors, wall_time_s=wall,
        n_evals=problem.n_evals + sub_evals, n_samples=data.n, n_masked=data.n_masked,
        n_angle_cut=data.n_angle_cut, weighting=data.weighting, max_theta_deg=data.max_theta_deg,
        stages=stages, hessian_condition=cond, warnings=warnings, trace=problem.trace_array(),
        ns_per_sample=eval_ns_per_sample(model, problem.layout.to_params(x), data),
        n_negative=data.n_negative, n_metric_masked=data.n_unusable(metric),
        bands_option=opts.bands, noise_option=opts.noise,
    )
    if opts.uncertainty and problem.layout.size:
        from brdfdb.fit.uncertainty import sample_posterior

        try:
            sample_posterior(problem, result, x, rng, walkers=opts.walkers, max_steps=opts.max_steps,
                             noise=opts.noise,
                             **({} if opts.max_time_s is None else {"max_time_s": opts.max_time_s}))
            result.warnings += posterior_warnings(problem, result.estimates)
        except (ValueError, np.linalg.LinAlgError) as exc:
            # e.g. a degenerate posterior (all-zero data): emcee refuses linearly dependent
            # walkers. The optimum stands; the record says the intervals are missing and why.
            result.mcmc, result.chain = None, None
            for est in result.estimates:
                est.percentiles = est.tau = est.ess = None
            result.warnings.append(mcmc_failed(str(exc)))
    return result


def _noise_weighted(problem: Problem, x: FloatArray, seed: int, stages: list[str]) -> FloatArray:
    """Under a stated mixed noise (``--noise mixed``) the reported optimum is the likelihood's
    mode, the optimum weighted by the noise model fitted at the metric's optimum x (feasible
    weighted least squares): the estimate the posterior is of, and under signal-dependent noise
    a better one than the equal-weight optimum, which leans on the noisiest samples. x when the
    weighted polish fails or the noise has no signal-dependent part."""
    from brdfdb.fit.uncertainty import weighted_optimum

    noise, _, x_w, exact = weighted_optimum(problem, x, "mixed", np.random.default_rng(seed))
    if noise.kind != "mixed" or not exact:
        return x
    stages.append(f"polish under the mixed noise's weights (a {noise.a:.3g}, b {noise.b:.3g})")
    return x_w


def eval_ns_per_sample(model: Model, params: dict, data: FitData) -> float:
    """The model's evaluation cost in ns per direction pair (all fitted channels), from directions.

    ``model.eval`` on the first ``EVAL_TIMING_ROWS`` kept pairs (geometry included, as a renderer
    would pay it), min of ``EVAL_TIMING_REPEATS`` runs: the cost of the model, not of the fitter
    (whose trials read grouped sums, not samples) nor of process warm-up (the first call is
    discarded).
    """
    k = min(data.n, EVAL_TIMING_ROWS)
    wi, wo = data.wi[:k], data.wo[:k]
    best = np.inf
    with np.errstate(all="ignore"):
        for i in range(EVAL_TIMING_REPEATS + 1):
            t = time.perf_counter()
            model.eval(params, wi, wo)
            if i:  # the first run pays one-time costs (imports, caches)
                best = min(best, time.perf_counter() - t)
    return 1e9 * best / max(k, 1)


def _search(problem: Problem, spec: OptimizerSpec, rng: np.random.Generator,
            subsample: bool) -> tuple[int, list[str]]:
    """Shape search, on a subsample first for large data; returns (subsample evaluations, stages)."""
    data = problem.data
    large = data.y.size > SUBSAMPLE_ABOVE and data.n > SUBSAMPLE_ROWS
    # With grouped Gram sums (a LinearForm) a trial reads the U distinct values, not the samples:
    # when U is small the search runs on all data, exactly, and needs no subsample. A per-pair
    # form (anisotropic Schlick models) reads every pair per trial and is subsampled as a model is.
    form = problem.form
    few = form is not None and not form.per_pair and form.q.size <= GROUPED_EXACT_MAX
    if not (subsample and problem.searched and large) or few:
        _, _, stages = search_shape(problem, spec)
        return 0, stages
    sub = Problem(problem.model, importance_subsample(data, SUBSAMPLE_ROWS, rng), problem.metric,
                  use_form=problem.form is not None)
    sub.t0 = problem.t0
    u, _, stages = search_shape(sub, spec)
    _, _, polish = search_shape(problem, spec, u0=u, polish_only=True, ftol_rel=POLISH_FTOL_REL)
    stages = [f"subsample of {sub.data.n} rows: {s}" for s in stages] + [f"all data: {s}" for s in polish]
    return sub.n_evals, stages


def _diagnostic_problem(problem: Problem, rng: np.random.Generator) -> Problem:
    """The problem itself, or for large data an importance subsample (the conditioning of the
    Hessian is a property of the design, which the subsample keeps; the errors stay exact)."""
    if problem.data.y.size <= SUBSAMPLE_ABOVE or problem.data.n <= SUBSAMPLE_ROWS:
        return problem
    # Per-sample residuals only: no grouped sums (their sort) for the subsample.
    return Problem(problem.model, importance_subsample(problem.data, SUBSAMPLE_ROWS, rng), problem.metric,
                   use_form=False)


def _model_params(problem: Problem, x: FloatArray) -> dict[str, float | list[float]]:
    out: dict[str, float | list[float]] = {}
    for name, value in problem.layout.to_params(x).items():
        is_list = isinstance(value, np.ndarray)
        out[name] = [float(v) for v in np.atleast_1d(value)] if is_list else float(value)
    return out


def _estimates(problem: Problem, x: FloatArray) -> list[ParamEstimate]:
    lay = problem.layout
    return [ParamEstimate(label=e.label, name=e.param.name,
                          channel=None if e.channel is None else lay.channels[e.channel], unit=e.param.unit,
                          value=float(x[i]), lower=e.param.lower, upper=e.param.upper)
            for i, e in enumerate(lay.entries)]


# -- the warnings raised here: each code's plain words, and the function that builds it ---------

_K = WarningKind
register(
    _K("mcmc-failed",
       "The uncertainty sampler could not run ({message}): the fit has no intervals.",
       "Use the best-fit values only; the fit itself stands."),
)


def mcmc_failed(message: str) -> FitWarning:
    message = " ".join(message.split())
    return FitWarning("mcmc-failed", {"message": message}, f"MCMC not run, no intervals: {message}")
