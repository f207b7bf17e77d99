"""``--noise mixed``: the reported optimum is the one weighted by the fitted noise model.

References: the fit's own equal-weight optimum (``--noise additive``, the same search) and the
weighted objective rebuilt here from the noise model fitted at it; the known parameters of
synthetic data with signal-proportional noise (:func:`brdfdb.fit.synthetic.synthetic_measurement`).
"""

from __future__ import annotations

import numpy as np

from brdfdb.evaluation.data import prepare_data
from brdfdb.evaluation.metrics import get_metric
from brdfdb.fit import FitOptions, fit
from brdfdb.fit.layout import Layout
from brdfdb.fit.objective import Problem
from brdfdb.fit.synthetic import synthetic_measurement
from brdfdb.fit.uncertainty import weighted_optimum
from brdfdb.models import get_model
from tests.directions import random_directions

KEY = "blinn1977:classic"
TRUE = {"kd": [0.2], "ks": [0.5], "n": 60.0}


def _measure(seed: int, n: int = 300):
    rng = np.random.default_rng(seed)
    wi, wo = random_directions(n, rng)
    return synthetic_measurement(get_model(KEY), TRUE, wi, wo, 0.002, rng, rel_sigma=0.05)


def _fit(m, noise: str):
    return fit(m, KEY, FitOptions(uncertainty=False, noise=noise, weighting="unit"))


def _x(r) -> np.ndarray:
    return np.array([e.value for e in r.estimates])


def test_the_mixed_optimum_minimises_the_noise_weighted_error() -> None:
    m = _measure(1)
    plain, mixed = _fit(m, "additive"), _fit(m, "mixed")
    assert any("mixed noise's weights" in s for s in mixed.stages)
    assert not any("mixed noise's weights" in s for s in plain.stages)
    problem = Problem(get_model(KEY), prepare_data(m, weighting="unit"), get_metric("l2"))
    noise, wp, _, _ = weighted_optimum(problem, _x(plain), "mixed", np.random.default_rng(0))
    assert noise.kind == "mixed"
    assert wp.exact_error(_x(mixed)) <= wp.exact_error(_x(plain)) * (1 + 1e-9)
    # it is not the equal-weight optimum: its l2 error is the larger, and is the one reported
    assert mixed.error >= plain.error * (1 - 1e-9)
    assert mixed.error == problem.exact_error(_x(mixed))


def test_the_mixed_optimum_is_nearer_the_truth_under_proportional_noise() -> None:
    # the efficient estimator under the noise that is there: over 8 seeded sets the model's
    # error against the noise-free truth is smaller weighted than equal-weight
    model = get_model(KEY)
    layout = Layout(model, ("c0",))
    far = {"additive": [], "mixed": []}
    for seed in range(8):
        m = _measure(10 + seed)
        d = prepare_data(m, weighting="unit")
        f_true = model.eval(TRUE, d.wi, d.wo) * d.cos_i[:, None]
        for noise in far:
            f = model.eval(layout.to_params(_x(_fit(m, noise))), d.wi, d.wo) * d.cos_i[:, None]
            far[noise].append(float(np.sqrt(np.mean((f - f_true) ** 2))))
    assert np.mean(far["mixed"]) < np.mean(far["additive"])
