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


def test_all_zero_samples_fit_without_warnings_and_without_intervals() -> None:
    m = zero_measurement()
    assert not m.values.any()
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # 0/0 in log L used to warn here
        r = fit(m, "cook-torrance", FitOptions(bands="all", max_time_s=1.0))
    # nothing measured: sigma has no scale, so no intervals (not ones the floor would make up)
    assert r.error == 0.0 and r.mcmc is None
    assert any(w.code == "mcmc-failed" and "every value the fit uses is 0" in w.text for w in r.warnings)


def test_exact_fit_of_nonzero_data_samples_about_the_floor() -> None:
    m = zero_measurement(20)
    m.values[:] = 0.1  # a constant BRDF: Lambert kd = 0.1 pi (f = kd / pi) fits it exactly
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        r = fit(m, "lambert", FitOptions(bands="all", max_time_s=1.0))
    assert r.mcmc is not None
    rms = float(np.sqrt(np.mean((0.1 * prepare_data(m, "all").cos_i) ** 2)))  # phi(y) = f cos theta_i
    sigma = r.chain[..., -1].astype(np.float64)  # the sampled noise scale, every kept draw
    # its prior spans three decades either side of the floor, ERROR_FLOOR_REL of the data's RMS
    # under the sampler's weights (a mixed noise model reweights the entries, and the sampled
    # scale is relative to their mean: one more decade of margin either side); the exact fit's
    # own error (about 1e-17) would put it far below
    assert r.error < 1e-4 * ERROR_FLOOR_REL * rms
    assert np.all(sigma >= 1e-4 * ERROR_FLOOR_REL * rms) and np.all(sigma <= 1e4 * ERROR_FLOOR_REL * rms)


def test_floor_is_relative_to_the_data_and_never_raises_a_real_error() -> None:
    m = zero_measurement(20)
    m.values[:] = 0.5
    data = prepare_data(m, "all")
    p = Problem(get_model("lambert"), data, get_metric("l2"))
    x = np.array([0.5 * np.pi])
    rms = float(np.sqrt(np.sum(p.wv_norm * p.phi_y**2)))
    assert best_fit_error(p, x) == max(p.exact_error(x), ERROR_FLOOR_REL * rms)
    y = np.array([0.3 * np.pi])  # a wrong kd: its error is far above the floor and kept as it is
    assert best_fit_error(p, y) == p.exact_error(y) > 1e3 * ERROR_FLOOR_REL * rms
    post = Posterior(p, y)
    assert np.isclose(post.s_lo, np.log10(p.exact_error(y)) - 3.0)
