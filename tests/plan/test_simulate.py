"""The simulated acquisition's scoring (brdfdb/plan/simulate.py), on a small Blinn-Phong truth."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from brdfdb.evaluation.data import prepare_data
from brdfdb.measurement import Channels
from brdfdb.models import get_model
from brdfdb.plan import simulate as sim
from brdfdb.plan.candidates import hemisphere_grid

PARAMS = {"kd": [0.3], "ks": [0.4], "n": 60.0}
SIGMA, REL = 0.002, 0.02


@pytest.fixture(scope="module")
def truth() -> sim.Truth:
    grid = hemisphere_grid(80.0, 20.0, theta_step_deg=10.0)
    return sim.model_truth("plastic", get_model("blinn1977:classic"), PARAMS, grid, SIGMA, REL,
                         Channels.spectral([550.0]))


def test_needed_is_the_count_from_which_the_error_stays_within() -> None:
    run = sim.Run("x", counts=[8, 12, 16, 24], curves={sim.PRIMARY: [2.0, 1.0, 1.2, 1.05]})
    assert run.needed(1.1) == 24  # within at 12, out again at 16: within for good from 24
    assert run.needed(1.0) is None
    run.curves[sim.PRIMARY][2] = 1.09
    assert run.needed(1.1) == 12


def test_expected_error_of_the_truth_is_the_noise(truth: sim.Truth) -> None:
    # Reference: the noise variance of f cos(theta_i) written out from the simulation's noise,
    # SIGMA^2 (additive on f cos) + (REL f cos)^2, averaged over the candidates.
    rng = np.random.default_rng(1)
    scorer = sim.Scorer(truth, "blinn1977:classic", sim.all_data(truth, rng))
    model = get_model("blinn1977:classic")
    f = model.eval(PARAMS, scorer.ref.wi, scorer.ref.wo)
    fc = f * scorer.ref.cos_i[:, None]
    assert np.isclose(scorer.expected(f, "l2"), np.sqrt(SIGMA**2 + np.mean((REL * fc) ** 2)), rtol=1e-12)
    # ... and it is the mean squared error against new noisy measurements (Monte Carlo, 400 draws)
    fresh = [sim.Scorer(truth, "blinn1977:classic", sim.all_data(truth, rng)).in_sample(f, "l2") ** 2
             for _ in range(400)]
    assert np.isclose(np.mean(fresh), scorer.expected(f, "l2") ** 2, rtol=0.03)
    # a wrong parameter adds its own error on top of the noise, in squares
    g = model.eval({**PARAMS, "n": 40.0}, scorer.ref.wi, scorer.ref.wo)
    model_part = np.mean(((g - f) * scorer.ref.cos_i[:, None]) ** 2)
    assert np.isclose(scorer.expected(g, "l2") ** 2, scorer.expected(f, "l2") ** 2 + model_part, rtol=1e-12)


def test_median_estimate_and_missed_search(truth: sim.Truth) -> None:
    rng = np.random.default_rng(2)
    everything = sim.all_data(truth, rng)
    rows = rng.choice(truth.candidates.n, 40, replace=False)
    m = sim.measurement(truth, rows, everything.values[rows])
    r = sim._fit(m, "blinn1977:classic", truth)
    scorer = sim.Scorer(truth, "blinn1977:classic", everything)
    med = scorer.estimate(r, "median")
    n_median = next(e.percentiles["50"] for e in r.estimates if e.name == "n")
    assert med["n"] == pytest.approx(n_median, rel=1e-12)
    assert scorer.estimate(r, "optimum") is r.params
    # the fit's own objective (told the noise is mixed: weighted by the noise model) is at most
    # the truth's on its samples: its search found the optimum
    assert not sim.search_missed(r, m, truth, r)
    # its equal-weight l2 error need not be (it is not the equal-weight optimum), but a fit whose
    # parameters are off is caught
    off = dataclasses.replace(r, params={**r.params, "n": 0.7 * float(r.params["n"])})
    assert sim.search_missed(off, m, truth, r)
    # a refit told nothing of the noise is its l2 optimum, at most the truth's l2 error there
    auto = dataclasses.replace(truth, noise="auto")
    r_auto = sim._fit(m, "blinn1977:classic", auto)
    data = prepare_data(m, "all")
    from brdfdb.evaluation.metrics import get_metric, metric_error

    e_truth = metric_error(get_metric("l2"), get_model("blinn1977:classic").eval(PARAMS, data.wi, data.wo),
                           data.y, data.cos_i, data.w_valid, data.scales())
    assert r_auto.error <= e_truth
    assert not sim.search_missed(r_auto, m, auto, r_auto)


def test_grid_rows_are_distinct_and_of_the_count(truth: sim.Truth) -> None:
    for n in (8, 12, 16, 24):
        rows = sim.grid_rows(truth.candidates, n)
        assert rows.size == n and np.unique(rows).size == n
