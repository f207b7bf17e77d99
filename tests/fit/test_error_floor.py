"""A fit that reproduces its data exactly (a few samples, all 0): sigma's prior stays finite.

The case is the one the planning benchmark met on the Cornell acryl_blue at 550 nm, where 86% of
the measured values are exactly 0 and 8 random directions were often all 0: the best fit's
error was 0, sigma's prior was centred at 1e-300 and log L was 0/0 (numpy RuntimeWarnings).
"""

from __future__ import annotations

import warnings

import numpy as np

from brdfdb.evaluation.data import prepare_data
from brdfdb.evaluation.metrics import get_metric
from brdfdb.fit import FitOptions, fit
from brdfdb.fit.likelihood import ERROR_FLOOR_REL, Posterior, best_fit_error
from brdfdb.fit.objective import Problem
from brdfdb.fit.synthetic import synthetic_measurement
from brdfdb.measurement import Channels
from brdfdb.models import get_model
from tests.directions import random_directions


def zero_measurement(n: int = 8):
    rng = np.random.default_rng(5)
    wi, wo = random_directions(n, rng)
    return synthetic_measurement(get_model("lambert"), {"kd": [0.0]}, wi, wo, 0.0, rng, name="dark",
                                 channels=Channels.spectral([550.0]))


def test_exact_fit_of_all_zero_data_samples_without_warnings() -> None:
    m = zero_measurement()
    assert not m.values.any()
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # 0/0 in log L used to warn here
        r = fit(m, "cook-torrance", FitOptions(bands="all", max_time_s=1.0))
    assert r.error == 0.0 and r.mcmc is not None
    sigma = r.mcmc["noise_sigma"]
    # all-zero data has no scale (Scales: 1), so the floor is ERROR_FLOOR_REL itself and sigma's
    # prior spans three decades either side of it
    assert 1e-3 * ERROR_FLOOR_REL <= sigma["2.5"] <= sigma["97.5"] <= 1e3 * ERROR_FLOOR_REL


def test_floor_is_relative_to_the_data_and_never_raises_a_real_error() -> None:
    m = zero_measurement(20)
    m.values[:] = 0.5  # a constant BRDF: Lambert kd = 0.5 pi (f = kd / pi) fits it exactly
    data = prepare_data(m, "all")
    p = Problem(get_model("lambert"), data, get_metric("l2"))
    x = np.array([0.5 * np.pi])
    rms = float(np.sqrt(np.sum(p.wv_norm * p.phi_y**2)))
    assert best_fit_error(p, x) == max(p.exact_error(x), ERROR_FLOOR_REL * rms)
    y = np.array([0.3 * np.pi])  # a wrong kd: its error is far above the floor and kept as it is
    assert best_fit_error(p, y) == p.exact_error(y) > 1e3 * ERROR_FLOOR_REL * rms
    post = Posterior(p, y)
    assert np.isclose(post.s_lo, np.log10(p.exact_error(y)) - 3.0)
