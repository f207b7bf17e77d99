"""A stored fit's posterior, read back for planning: draws, covariance, noise and metric.

A fit record (:mod:`brdfdb.fit.result`) keeps the emcee chain as the fit array ``chain``
(steps, walkers, P + 1), float32, in natural units, its columns the record's ``estimates`` in
order and then the noise scale sigma. Planning works in the sampler's coordinates (log10 for
log-scale parameters, :class:`brdfdb.fit.layout.Layout`): the posterior is closest to normal
there, and a D-optimal choice does not depend on the coordinates anyway (a change of coordinates
multiplies every determinant by the same factor at a given parameter value).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from brdfdb.defaults import MAX_THETA_DEG
from brdfdb.errors import BrdfdbError
from brdfdb.evaluation.metrics import Metric, Scales, get_metric
from brdfdb.fit.layout import Layout
from brdfdb.measurement import Measurement
from brdfdb.models import get_model
from brdfdb.models.base import Model
from brdfdb.records import FitRecord
from brdfdb.safemath import FloatArray

#: Posterior draws the expected information is averaged over (evenly spaced through the chain).
PLAN_DRAWS = 24
#: Draws behind each predicted value and standard deviation written to the plan (model values only:
#: cheap next to the Jacobians).
PREDICT_DRAWS = 400
#: Ridge added to the posterior covariance's diagonal, relative to each parameter's own posterior
#: variance: against round-off only, so it never widens the prior the plan is measured against.
#: (Relative to the search span it was not harmless: Blinn-Phong's ks spans 1e6 sr^-1, so a ridge
#: of 1e-12 span^2 gave ks a prior sd of 1 sr^-1 against a chain's 7e-4, and every plan a
#: predicted 99.9% shrinkage of ks.)
COV_RIDGE = 1e-12
#: Standard deviation assumed for a parameter whose chain never moved (variance 0), relative to
#: its search span: the chain says nothing about it, so it is not claimed known to better than a
#: millionth of its range.
FROZEN_SD_REL = 1e-6


@dataclass
class PlanPosterior:
    """What planning needs of one fit: the model on its channels, posterior draws and noise.

    ``draws`` (S, P) natural units; ``u`` (S, P) the same in search coordinates; ``sigma`` (S,)
    the noise scale of each draw (metric units); ``cov`` (P, P) the posterior covariance in
    search coordinates; ``noise_kind`` ``additive`` or ``mixed`` with ``noise_a``, ``noise_b``
    (:class:`brdfdb.fit.likelihood.NoiseModel`).
    """

    fit_id: int | None
    record: dict[str, Any]
    model: Model
    layout: Layout
    metric: Metric
    scales: Scales
    draws: FloatArray
    u: FloatArray
    sigma: FloatArray
    cov: FloatArray
    noise_kind: str
    noise_a: float
    noise_b: float
    more_draws: FloatArray  # (M, P) natural units, M up to PREDICT_DRAWS, for predictions

    @property
    def labels(self) -> list[str]:
        return self.layout.labels

    @property
    def channels(self) -> tuple[str, ...]:
        return self.layout.channels

    def params(self, x: FloatArray) -> dict[str, float | FloatArray]:
        """Natural-unit vector -> the dict a model evaluates."""
        return self.layout.to_params(x)

    def natural(self, u: FloatArray) -> FloatArray:
        return self.layout.from_search(u)


def choose_fit(name: str, records: Sequence[FitRecord | dict[str, Any]], model: str | None) -> dict[str, Any]:
    """The fit to plan from (its JSON record with its id): of ``model`` when given (alias, key or
    module name), else the selected fit, else the lowest error; among fits with a chain first."""
    records = [r if isinstance(r, dict) else {"id": r.id, **r.to_json()} for r in records]
    fits = records
    if model is not None:
        key = get_model(model).key
        fits = [r for r in records if r.get("model") == key]
        if not fits:
            have = ", ".join(sorted({str(r.get("model")) for r in records})) or "none"
            raise BrdfdbError(f"{name}: no {key} fit (its fits: {have}); brdfdb fit {name} --models {model} "
                              "makes one")
    if not fits:
        raise BrdfdbError(f"{name}: no fits to plan from; brdfdb fit {name} makes them (with their "
                          "posterior)")
    with_chain = [r for r in fits if r.get("mcmc") and r["mcmc"].get("method") != "laplace"
                  and (r["mcmc"].get("kept_steps") or 0) > 0]
    pool = with_chain or fits
    selected = [r for r in pool if (r.get("selection") or {}).get("selected")]
    return (selected or sorted(pool, key=lambda r: _error_key(r)))[0]


def _error_key(r: dict[str, Any]) -> float:
    e = r.get("error")
    return float(e) if isinstance(e, int | float) else np.inf


def no_posterior_reason(name: str, record: dict[str, Any], arrays: dict[str, np.ndarray]) -> str | None:
    """Why a fit has no posterior to plan from (None: it has one)."""
    model = record.get("model")
    again = f"fit it again with its posterior: brdfdb fit {name} --models {model} --refit"
    mcmc = record.get("mcmc")
    if not mcmc:
        return f"{name}: the {model} fit has no posterior (it was fitted without uncertainty); {again}"
    if mcmc.get("method") == "laplace" or "chain" not in arrays:
        return (f"{name}: the {model} fit has only Laplace intervals, no posterior chain (the sampler had no "
                f"time to run); {again} --mcmc-time 30")
    return None


def read_posterior(name: str, record: dict[str, Any], arrays: dict[str, np.ndarray], scales: Scales,
                   draws: int = PLAN_DRAWS) -> PlanPosterior:
    """The posterior of a stored fit (record and its arrays from :meth:`brdfdb.store.Store.fits`
    and :meth:`~brdfdb.store.Store.fit_arrays`); ``scales`` are the data's (the ``rel`` and
    ``cbrt`` metrics need them: :meth:`brdfdb.evaluation.data.FitData.scales`)."""
    why = no_posterior_reason(name, record, arrays)
    if why:
        raise BrdfdbError(why)
    model = get_model(str(record["model"]))
    layout = Layout(model, tuple(record["channels"]))
    chain = np.asarray(arrays["chain"], dtype=np.float64)
    labels = [e["label"] for e in record.get("estimates") or []]
    if chain.ndim != 3 or chain.shape[-1] != layout.size + 1 or labels != layout.labels:
        raise BrdfdbError(f"{name}: the {model.key} fit's chain {chain.shape} does not match its parameters "
                          f"({', '.join(layout.labels)} and sigma); fit it again with --refit")
    flat = chain.reshape(-1, chain.shape[-1])
    flat = flat[np.all(np.isfinite(flat), axis=1)]
    if flat.shape[0] < 2:
        raise BrdfdbError(f"{name}: the {model.key} fit's chain holds no finite draws; fit it again with "
                          "--refit")
    u_all = to_search(layout, flat[:, :-1])
    cov = prior_covariance(layout, u_all)
    lo_n, hi_n = (np.array(b) for b in zip(*[e.bounds for e in layout.entries], strict=True))
    pick = _evenly(flat.shape[0], draws)
    x = np.clip(flat[pick, :-1], lo_n, hi_n)
    more = np.clip(flat[_evenly(flat.shape[0], PREDICT_DRAWS), :-1], lo_n, hi_n)
    noise = (record.get("mcmc") or {}).get("noise") or {}
    kind = "mixed" if noise.get("model") == "mixed" else "additive"
    a = _median(noise.get("a_percentiles")) if kind == "mixed" else 0.0
    b = _median(noise.get("b_percentiles")) if kind == "mixed" else 0.0
    return PlanPosterior(
        fit_id=record.get("id"), record=record, model=model, layout=layout,
        metric=get_metric(str(record.get("metric") or "l2")), scales=scales, draws=x,
        u=to_search(layout, x), sigma=_sigma(flat[pick, -1], record), cov=cov,
        noise_kind=kind, noise_a=a, noise_b=b, more_draws=more)


def prior_covariance(layout: Layout, u: FloatArray) -> FloatArray:
    """The chain's covariance (P, P) in search coordinates from its draws ``u`` (M, P), with a
    ridge relative to each variance (a frozen parameter: FROZEN_SD_REL of its span)."""
    cov = np.atleast_2d(np.cov(u, rowvar=False))
    lo, hi = layout.search_bounds()
    var = np.diagonal(cov).copy()
    frozen = ~(var > 0)
    var[frozen] = (FROZEN_SD_REL * (hi - lo)[frozen]) ** 2
    cov[frozen, :] = 0.0
    cov[:, frozen] = 0.0
    return cov + np.diag(np.where(frozen, var, COV_RIDGE * var) + 1e-300)


def to_search(layout: Layout, x: FloatArray) -> FloatArray:
    """Natural units (M, P) -> search coordinates, every row at once (Layout.to_search does one)."""
    lo, hi = (np.array(b) for b in zip(*[e.bounds for e in layout.entries], strict=True))
    logs = np.array([e.log for e in layout.entries], dtype=bool)
    clipped = np.clip(x, lo, hi)
    return np.where(logs, np.log10(np.where(logs, clipped, 1.0)), x)


def _sigma(s: FloatArray, record: dict[str, Any]) -> FloatArray:
    """The draws' noise scales; one that is not a positive number (the sampler draws sigma as
    10^u, so only a damaged or hand-made chain has one) is the fit's error, sigma's best fit."""
    e = record.get("error")
    fallback = float(e) if isinstance(e, int | float) and np.isfinite(e) and e > 0 else 1.0
    return np.where(np.isfinite(s) & (s > 0), s, fallback)


def _evenly(n: int, k: int) -> np.ndarray:
    """min(k, n) indices evenly spaced over range(n) (draws from the whole chain, not its end)."""
    return np.linspace(0, n - 1, min(k, n)).round().astype(int)


def posterior_for(name: str, m: Measurement, record: dict[str, Any], arrays: dict[str, np.ndarray],
                  draws: int = PLAN_DRAWS) -> PlanPosterior:
    """:func:`read_posterior` with the data scales of the fit's own samples of ``m`` (its bands,
    angle cut and weighting, as the record states them)."""
    from brdfdb.evaluation.data import prepare_data

    why = no_posterior_reason(name, record, arrays)
    if why:  # before preparing the data: the reason is the answer
        raise BrdfdbError(why)
    bands = record.get("bands")
    cut = float(record.get("max_theta_deg") or MAX_THETA_DEG)
    data = prepare_data(m, None if not bands else ",".join(f"{b:g}" for b in bands),
                        cut, str(record.get("weighting") or "auto"))
    return read_posterior(name, record, arrays, data.scales(), draws)


def _median(pct: dict[str, float] | None) -> float:
    v = (pct or {}).get("50")
    return float(v) if isinstance(v, int | float) and np.isfinite(v) and v >= 0 else 0.0
