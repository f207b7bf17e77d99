"""Posterior intervals: calibration on synthetic data with known truth, reproducibility.

Calibration (Cook, Gelman & Rubin 2006 style coverage check): 200 synthetic data sets per
model and noise, 150 samples each, normal noise on f cos(theta_i) (:mod:`brdfdb.fit.synthetic`):
additive (sd 0.02, as the additive likelihood assumes), proportional (5% of f, as goniometric
noise grows with the signal) and mixed (0.01 plus 5% of f), all fitted with the default noise
model ``auto``; the 68% interval (16-84th percentile) must contain the truth in 58-78% of sets
and the 95% interval (2.5-97.5th) in 89-99%, for every parameter. Under 5% proportional noise
the additive likelihood alone gave Blinn-Phong's ks 55% and 85% (60 sets): too narrow.
Proportional and mixed noise are checked on the two models with shape parameters (Lambert's
one linear parameter adds run time, not a new way to fail); the noise model's own fit (a, b
recovered, the choice) is tested on its own below.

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
from brdfdb.fit.synthetic import synthetic_measurement
from brdfdb.measurement import Channels
from brdfdb.models import get_model
from tests.directions import random_directions

ONE = Channels(names=("v",))
SETS = 200
SAMPLES = 150
NOISE = 0.02
#: (additive sd on f cos(theta_i), relative sd on f) of each noise kind.
NOISES = {"additive": (NOISE, 0.0), "proportional": (0.0, 0.05), "mixed": (0.01, 0.05)}
CASES = {
    "lambert1760:default": {"kd": [0.3]},
    "blinn1977:classic": {"kd": [0.3], "ks": [2.0], "n": 100.0},
    "cook_torrance1982:beckmann_schlick": {"kd": [0.3], "ks": [0.5], "m": 0.2, "F0": [0.05]},
}


def _truth(params: dict, name: str) -> float:
    v = params[name]
    return float(v[0] if isinstance(v, list) else v)


CALIBRATED = [(key, "additive") for key in sorted(CASES)] + [
    (key, noise) for key in ("blinn1977:classic", "cook_torrance1982:beckmann_schlick")
    for noise in ("proportional", "mixed")]


@pytest.mark.slow
@pytest.mark.parametrize(("key", "noise"), CALIBRATED)
def test_intervals_are_calibrated(key: str, noise: str) -> None:
    model, params = get_model(key), CASES[key]
    sigma, rel = NOISES[noise]
    hits68, hits95 = [], []
    for s in range(SETS):
        rng = np.random.default_rng(10_000 + s)
        wi, wo = random_directions(SAMPLES, rng)
        m = synthetic_measurement(model, params, wi, wo, sigma, rng, channels=ONE, rel_sigma=rel)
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


# --- the noise model: its fit, its choice, its record ------------------------------------------

def _noisy(seed: int, n: int, sigma: float, rel: float, key: str = "blinn1977:classic"):
    model = get_model(key)
    rng = np.random.default_rng(seed)
    wi, wo = random_directions(n, rng)
    return model, synthetic_measurement(model, CASES[key], wi, wo, sigma, rng, channels=ONE, rel_sigma=rel)


def _noise_at_optimum(model, m, choice: str):
    from brdfdb.evaluation.data import prepare_data
    from brdfdb.evaluation.metrics import get_metric
    from brdfdb.fit.likelihood import fit_noise
    from brdfdb.fit.objective import Problem

    r = fit(m, model, FitOptions(uncertainty=False))
    problem = Problem(model, prepare_data(m), get_metric("l2"))
    return fit_noise(problem, np.array([e.value for e in r.estimates]), choice, np.random.default_rng(0))


def test_mixed_noise_recovers_the_generating_a_and_b() -> None:
    """Reference: the noise the data was made with (sd 0.01 on f cos(theta_i), 5% of f)."""
    model, m = _noisy(21, 4000, 0.01, 0.05)
    noise, shape = _noise_at_optimum(model, m, "mixed")
    assert noise.kind == "mixed" and shape is not None and np.all(shape > 0)
    assert noise.b == pytest.approx(0.05, rel=0.1)
    assert noise.a == pytest.approx(0.01, rel=0.2)


@pytest.mark.parametrize(("sigma", "rel", "kind"), [(0.02, 0.0, "additive"), (0.0, 0.05, "mixed"),
                                                    (0.01, 0.05, "mixed")])
def test_auto_chooses_the_noise_the_data_has(sigma: float, rel: float, kind: str) -> None:
    model, m = _noisy(22, 400, sigma, rel)
    noise, shape = _noise_at_optimum(model, m, "auto")
    assert noise.kind == kind and (shape is None) == (kind == "additive")
    assert noise.chosen_by.startswith("auto")


def test_the_record_holds_the_noise_model_and_its_a_and_b() -> None:
    model, m = _noisy(23, 300, 0.0, 0.05)
    r = fit(m, model, FitOptions(seed=4, noise="mixed"))
    assert r.mcmc is not None
    noise = r.mcmc["noise"]
    assert noise["model"] == "mixed" and noise["chosen_by"] == "--noise mixed"
    b = noise["b_percentiles"]
    assert b["2.5"] <= 0.05 <= b["97.5"] and b["2.5"] < noise["b"] < b["97.5"]
    assert noise["a_percentiles"]["50"] < 0.2 * 0.05 * noise["g_rms"]  # no additive part was put in
    rec = r.to_record()
    assert rec.mcmc["noise"]["model"] == "mixed"
    a = fit(m, model, FitOptions(seed=4, noise="additive"))
    assert a.mcmc is not None and a.mcmc["noise"]["model"] == "additive" and a.mcmc["noise"]["b"] == 0.0


def test_unknown_noise_model_is_a_user_error() -> None:
    from brdfdb.errors import BrdfdbError

    model, m = _noisy(24, 50, 0.02, 0.0)
    with pytest.raises(BrdfdbError, match="unknown noise model 'gaussian'; choose one of auto, additive"):
        fit(m, model, FitOptions(noise="gaussian"))


def test_fit_command_takes_the_noise_option(tmp_path, capsys) -> None:
    import json

    from brdfdb.cli.main import main
    from brdfdb.store import Store

    _, m = _noisy(25, 200, 0.0, 0.05, key="lambert1760:default")
    path = tmp_path / "s.sqlite"
    with Store(path) as store:
        store.ingest(m)
    assert main(["fit", m.name, "--models", "lambert", "--noise", "mixed", "--store", str(path)]) == 0
    capsys.readouterr()
    assert main(["fits", m.name, "--json", "--store", str(path)]) == 0
    (rec,) = json.loads(capsys.readouterr().out)
    assert rec["mcmc"]["noise"]["model"] == "mixed"
    # another noise model is another run, not "fitted already"
    assert main(["fit", m.name, "--models", "lambert", "--noise", "additive", "--store", str(path)]) == 0
    assert "fitted already" not in capsys.readouterr().out
    assert main(["fits", m.name, "--json", "--store", str(path)]) == 0
    (rec,) = json.loads(capsys.readouterr().out)
    assert rec["mcmc"]["noise"]["model"] == "additive"
    assert main(["fit", m.name, "--noise", "poisson", "--store", str(path)]) != 0


def test_fit_command_sets_the_chain_limits(tmp_path, capsys) -> None:
    """--mcmc-steps and --mcmc-time reach the sampler: the record states the limits it ran under."""
    import json

    from brdfdb.cli.main import main
    from brdfdb.store import Store

    _, m = _noisy(26, 200, 0.02, 0.0, key="lambert1760:default")
    path = tmp_path / "s.sqlite"
    with Store(path) as store:
        store.ingest(m)
    assert main(["fit", m.name, "--models", "lambert", "--mcmc-steps", "60", "--mcmc-time", "3",
                 "--store", str(path)]) == 0
    capsys.readouterr()
    assert main(["fits", m.name, "--json", "--store", str(path)]) == 0
    (rec,) = json.loads(capsys.readouterr().out)
    assert rec["mcmc"]["max_steps"] == 60 and rec["mcmc"]["max_time_s"] == 3.0
    assert rec["mcmc"]["steps"] <= 60
