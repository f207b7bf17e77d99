"""Posterior intervals: calibration on synthetic data with known truth, reproducibility.

Calibration (Cook, Gelman & Rubin 2006 style coverage check): 200 synthetic data sets per
model, 150 samples each, normal noise on f cos(theta_i) as the likelihood assumes
(:mod:`brdfdb.fit.synthetic`); the 68% interval (16-84th percentile) must contain the truth in
58-78% of sets and the 95% interval (2.5-97.5th) in 89-99%, for every parameter.

Why 200 sets: at 100 sets the binomial spread is 4.7 and 2.2 percentage points, so the bands
were about 2 sigma, and with 9 parameters x 2 levels a chance failure somewhere was likely.
It happened: Blinn-Phong's kd covered 57% in sets 0-99. Run on 400 sets, the same setup gave
63.5% +- 2.4% (blocks of 100: 57, 71, 56, 70%) and 93.8% +- 1.2% at 95%, with ks and n at
66.8/94.2% and 68.2/94.2%, and the independence move leaves its target invariant
(tests/fit/test_linear_form.py): chance, not a miscalibration. At 200 sets the spread is 3.3
and 1.5 points, so the unchanged bands are 3 sigma at 68% and 2.6 sigma at 95%.
Seeds are fixed: the outcome is reproducible.
"""

from __future__ import annotations

import numpy as np
import pytest

from brdfdb.fit import FitOptions, fit
from brdfdb.fit.synthetic import random_directions, synthetic_measurement
from brdfdb.measurement import Channels
from brdfdb.models import get_model

ONE = Channels(names=("v",))
SETS = 200
SAMPLES = 150
NOISE = 0.02
CASES = {
    "lambert1760:default": {"kd": [0.3]},
    "blinn1977:classic": {"kd": [0.3], "ks": [2.0], "n": 100.0},
    "cook_torrance1982:beckmann_schlick": {"kd": [0.3], "ks": [0.5], "m": 0.2, "F0": [0.05]},
}


def _truth(params: dict, name: str) -> float:
    v = params[name]
    return float(v[0] if isinstance(v, list) else v)


@pytest.mark.slow
@pytest.mark.parametrize("key", sorted(CASES))
def test_intervals_are_calibrated(key: str) -> None:
    model, params = get_model(key), CASES[key]
    hits68, hits95 = [], []
    for s in range(SETS):
        rng = np.random.default_rng(10_000 + s)
        wi, wo = random_directions(SAMPLES, rng)
        m = synthetic_measurement(model, params, wi, wo, NOISE, rng, channels=Channels(names=("v",)))
        r = fit(m, model, FitOptions(seed=s))
        assert r.mcmc is not None and r.mcmc["converged"], r.warnings
        hits68.append([e.percentiles["16"] <= _truth(params, e.name) <= e.percentiles["84"]
                       for e in r.estimates])
        hits95.append([e.percentiles["2.5"] <= _truth(params, e.name) <= e.percentiles["97.5"]
                       for e in r.estimates])
    cover68, cover95 = np.mean(hits68, axis=0), np.mean(hits95, axis=0)
    assert np.all((cover68 >= 0.58) & (cover68 <= 0.78)), cover68
    assert np.all((cover95 >= 0.89) & (cover95 <= 0.99)), cover95


def _one(seed: int):
    model = get_model("blinn1977:classic")
    rng = np.random.default_rng(5)
    wi, wo = random_directions(120, rng)
    m = synthetic_measurement(model, CASES["blinn1977:classic"], wi, wo, NOISE, rng, channels=ONE)
    return fit(m, model, FitOptions(seed=seed))


def test_same_seed_same_result_and_summary_is_complete() -> None:
    a, b = _one(3), _one(3)
    assert a.params == b.params
    assert [e.percentiles for e in a.estimates] == [e.percentiles for e in b.estimates]
    assert a.mcmc is not None
    for key in ("acceptance", "tau_max", "ess_min", "walkers", "steps", "noise_sigma"):
        assert key in a.mcmc
    assert a.chain is not None and np.all(np.isfinite(a.chain))
    est = a.estimates[0]
    assert est.percentiles["2.5"] <= est.percentiles["16"] <= est.percentiles["50"] <= est.percentiles["84"]


def test_short_chain_is_reported() -> None:
    model = get_model("blinn1977:classic")
    rng = np.random.default_rng(6)
    wi, wo = random_directions(120, rng)
    m = synthetic_measurement(model, CASES["blinn1977:classic"], wi, wo, NOISE, rng, channels=ONE)
    r = fit(m, model, FitOptions(seed=1, max_steps=40, walkers=10))
    assert r.mcmc is not None and not r.mcmc["converged"]
    assert any(w.code == "mcmc-short" and "shorter than 50 tau" in w.text for w in r.warnings)
