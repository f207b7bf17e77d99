"""Stiff cases: known parameters recovered (inside the 95% interval) from noisy synthetic data
for sharp lobes, grazing-dominated sampling and many exact zeros; near-Lambertian data fitted
with a lobe says the lobe is not determined. Noise model and directions: brdfdb.fit.synthetic.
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


def _inside95(result, truth: dict) -> list[str]:
    """Labels of parameters whose truth lies outside the 95% interval."""
    bad = []
    for e in result.estimates:
        t = truth[e.name]
        t = float(t[0] if isinstance(t, list) else t)
        if not e.percentiles["2.5"] <= t <= e.percentiles["97.5"]:
            bad.append(f"{e.label}: {t} not in [{e.percentiles['2.5']}, {e.percentiles['97.5']}]")
    return bad


def _check_finite(result) -> None:
    assert np.isfinite(result.error)
    for e in result.estimates:
        assert np.isfinite(e.value) and all(np.isfinite(v) for v in e.percentiles.values())


@pytest.mark.parametrize(("key", "truth"), [
    ("blinn1977:classic", {"kd": [0.2], "ks": [30.0], "n": 1e4}),
    ("cook_torrance1982:beckmann_schlick", {"kd": [0.2], "ks": [0.3], "m": 0.01, "F0": [0.05]}),
], ids=["blinn-phong n=1e4", "cook-torrance m=0.01"])
def test_sharp_lobes_are_recovered(key: str, truth: dict) -> None:
    rng = np.random.default_rng(11)
    wi, wo = random_directions(400, rng, specular_share=0.7)
    model = get_model(key)
    r = fit(synthetic_measurement(model, truth, wi, wo, 0.01, rng, channels=ONE), model, FitOptions(seed=2))
    _check_finite(r)
    assert not _inside95(r, truth)


def test_grazing_dominated_data_is_recovered() -> None:
    rng = np.random.default_rng(12)
    wi, wo = random_directions(600, rng, specular_share=0.6)
    grazing = (np.degrees(np.arccos(wi[:, 2])) > 60) & (np.degrees(np.arccos(wo[:, 2])) > 50)
    wi, wo = wi[grazing], wo[grazing]
    truth = {"kd": [0.1], "ks": [0.4], "m": 0.15, "F0": [0.04]}
    model = get_model("cook_torrance1982:beckmann_schlick")
    r = fit(synthetic_measurement(model, truth, wi, wo, 0.005, rng, channels=ONE), model, FitOptions(seed=3))
    _check_finite(r)
    assert not _inside95(r, truth)


def test_many_exact_zeros_are_fitted_finitely() -> None:
    """A black glossy surface: most samples read exactly 0 (below a noise floor, as Cornell's)."""
    rng = np.random.default_rng(13)
    wi, wo = random_directions(500, rng, specular_share=0.4)
    truth = {"kd": [0.0], "ks": [20.0], "n": 2000.0}
    model = get_model("blinn1977:classic")
    m = synthetic_measurement(model, truth, wi, wo, 0.002, rng, channels=ONE)
    exact = model.eval(truth, wi, wo)
    m.values[exact < 1e-3] = 0.0
    assert np.mean(m.values == 0) > 0.5
    r = fit(m, model, FitOptions(seed=4))
    _check_finite(r)
    assert r.params["n"] == pytest.approx(2000.0, rel=0.05)
    assert r.params["ks"][0] == pytest.approx(20.0, rel=0.05)
    assert r.params["kd"][0] < 0.01


def test_near_lambertian_data_says_the_lobe_is_not_determined() -> None:
    rng = np.random.default_rng(14)
    wi, wo = random_directions(300, rng)
    lambert = get_model("lambert1760:default")
    m = synthetic_measurement(lambert, {"kd": [0.5]}, wi, wo, 0.01, rng, channels=ONE)
    r = fit(m, "blinn1977:classic", FitOptions(seed=5))
    _check_finite(r)
    assert r.params["kd"][0] == pytest.approx(0.5, abs=0.02)
    # The lobe is not determined: the fit says so (a bound, conditioning or the chain's length).
    assert r.warnings


def test_fewer_values_than_parameters_is_warned() -> None:
    model = get_model("cook_torrance1982:beckmann_schlick")
    rng = np.random.default_rng(8)
    wi, wo = random_directions(2, rng)
    m = synthetic_measurement(model, {"kd": [0.3], "ks": [0.5], "m": 0.2, "F0": [0.05]}, wi, wo, 0.0, rng,
                              channels=Channels(names=("v",)))
    r = fit(m, model, FitOptions(uncertainty=False))
    assert any(w.code == "too-few-values" and w.params == {"n_values": 2, "n_params": 4}
               and "only 2 valid data values for 4 parameters" in w.text for w in r.warnings), r.warnings


def test_all_zero_data_keeps_the_fit_when_the_sampler_cannot_run() -> None:
    model = get_model("phong1975:classic")
    rng = np.random.default_rng(9)
    wi, wo = random_directions(300, rng)
    m = synthetic_measurement(model, {"kd": [0.0], "ks": [0.0], "n": 10.0}, wi, wo, 0.0, rng,
                              channels=Channels(names=("v",)))
    with np.errstate(all="ignore"):
        r = fit(m, model, FitOptions(seed=0))
    assert r.error == 0.0 and np.all(np.isfinite(r.to_record().errors["l2"]))
    # emcee refuses the degenerate posterior (linearly dependent walkers): the fit is kept and says so
    assert r.mcmc is None and any(w.code == "mcmc-failed" for w in r.warnings), r.warnings
    assert all(e.percentiles is None for e in r.estimates)
