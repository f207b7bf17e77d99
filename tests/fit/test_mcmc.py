"""The sampler's own estimators: autocorrelation time, frozen walkers, the adapted proposal; and
its time limit, honoured in steps under a clock that the test drives."""

from __future__ import annotations

import warnings

import emcee
import numpy as np
import pytest

from brdfdb.evaluation.data import prepare_data
from brdfdb.evaluation.metrics import get_metric
from brdfdb.fit import FitOptions, fit
from brdfdb.fit.objective import Problem
from brdfdb.fit.synthetic import synthetic_measurement
from brdfdb.fit.uncertainty import (
    MIN_ESS,
    TAU_WALKERS,
    _adapted,
    _burn_and_tau,
    integrated_time,
    sample_posterior,
)
from brdfdb.measurement import Channels
from brdfdb.models import get_model
from tests.directions import random_directions


def _ar1(steps: int, walkers: int, dims: int, phi: float, seed: int) -> np.ndarray:
    """AR(1) chains x_t = phi x_{t-1} + e_t: integrated autocorrelation time (1 + phi) / (1 - phi)."""
    rng = np.random.default_rng(seed)
    x = np.zeros((steps, walkers, dims))
    x[0] = rng.standard_normal((walkers, dims)) / np.sqrt(1 - phi**2)
    for t in range(1, steps):
        x[t] = phi * x[t - 1] + rng.standard_normal((walkers, dims))
    return x


def test_integrated_time_is_emcees_estimator() -> None:
    chain = _ar1(1500, 12, 3, 0.7, seed=1)
    ours, stuck = integrated_time(chain)
    theirs = emcee.autocorr.integrated_time(chain, c=5, tol=0, quiet=True)
    np.testing.assert_allclose(ours, theirs, rtol=1e-10)
    assert not stuck.any()


def test_frozen_coordinate_is_flagged_without_numpy_warnings() -> None:
    chain = _ar1(800, 8, 3, 0.5, seed=2)
    chain[:, 3, 1] = 0.25  # one walker never moves in coordinate 1
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # emcee's own estimator warns (0/0) here
        tau, stuck = integrated_time(chain)
        burn, tau_b, stuck_b = _burn_and_tau(chain, None)
    assert stuck.tolist() == [False, True, False] and stuck_b.tolist() == [False, True, False]
    assert tau[1] == chain.shape[0]  # not converged, never a confident number
    assert tau_b[1] == chain.shape[0] - burn
    assert np.all(np.isfinite(tau))


def test_tau_from_a_subset_of_walkers_matches_the_truth() -> None:
    phi = 0.8
    truth = (1 + phi) / (1 - phi)
    chain = _ar1(3000, 4 * TAU_WALKERS, 2, phi, seed=3)
    _, tau, stuck = _burn_and_tau(chain, None)  # reads TAU_WALKERS of the walkers
    full, _ = integrated_time(chain[200:])
    assert not stuck.any()
    assert np.all(np.abs(tau / truth - 1) < 0.15), tau
    assert np.all(np.abs(tau / full - 1) < 0.1), (tau, full)


def test_adapted_proposal_is_the_chain_covariance_and_keeps_frozen_laplace_variance() -> None:
    rng = np.random.default_rng(4)
    cov_true = np.array([[1.0, 0.6, 0.0], [0.6, 2.0, 0.0], [0.0, 0.0, 0.0]])
    draws = rng.multivariate_normal([1.0, -1.0, 0.0], cov_true, size=(400, 20))  # (steps, walkers, 3)
    draws[..., 2] = 5.0  # coordinate 2 never moved
    laplace = np.diag([0.1, 0.1, 0.3])
    mu, cov = _adapted(np.array([0.0, 0.0, 5.0]), laplace, draws)
    np.testing.assert_allclose(mu[:2], [1.0, -1.0], atol=0.06)
    np.testing.assert_allclose(cov[:2, :2], cov_true[:2, :2], rtol=0.1, atol=0.05)
    assert cov[2, 2] == 0.3 and cov[0, 2] == 0.0 and mu[2] == 5.0
    assert np.all(np.linalg.eigvalsh(cov) > 0)


class TickClock:
    """A clock that advances ``tick`` seconds each time it is read: a sampler that reads it
    once per step sees time pass in proportion to its steps, whatever the machine's speed."""

    def __init__(self, tick: float) -> None:
        self.tick, self.now, self.reads = tick, 0.0, 0

    def __call__(self) -> float:
        self.reads += 1
        self.now += self.tick
        return self.now


def _posterior_run(max_time_s: float, clock: TickClock, max_steps: int | None = None, walkers: int = 8):
    model = get_model("blinn1977:classic")
    rng = np.random.default_rng(8)
    wi, wo = random_directions(120, rng)
    m = synthetic_measurement(model, {"kd": [0.3], "ks": [2.0], "n": 100.0}, wi, wo, 0.02, rng,
                              channels=Channels(names=("v",)))
    r = fit(m, model, FitOptions(seed=2, uncertainty=False))
    problem = Problem(model, prepare_data(m), get_metric("l2"))
    x = np.array([e.value for e in r.estimates])
    sample_posterior(problem, r, x, np.random.default_rng(2), max_time_s=max_time_s, max_steps=max_steps,
                     walkers=walkers, noise="additive", clock=clock)
    return r


def test_time_limit_is_checked_after_every_step() -> None:
    """Under a clock of 0.01 s per read and a 3.5 s limit the sampler may take at most 350 steps
    (it used to read the clock once per 100-step chunk, and ran to its step limit here). The
    limit leaves room for the 8 walkers and 40 steps, timed by one walker (one tick), so a chain
    runs; 8 walkers need more steps than that for 1,000 effective samples."""
    clock = TickClock(0.01)
    r = _posterior_run(3.5, clock)
    mc = r.mcmc
    assert mc is not None and mc["stopped_by"] == "time limit" and "method" not in mc
    assert mc["steps"] <= 350 and clock.reads <= 360
    assert mc["time_s"] <= 3.5 + 5 * clock.tick  # the stated overshoot: one step and the summary
    # the diagnostics survive the early stop, and say why the chain was still growing
    assert np.isfinite(mc["tau_max"]) and 0 < mc["ess_min"] < MIN_ESS and isinstance(mc["converged"], bool)
    assert any(w.code == "mcmc-time-limit" and "time limit" in w.text for w in r.warnings)
    assert all(e.percentiles is not None for e in r.estimates)


def test_step_limit_and_convergence_are_told_apart_from_the_time_limit() -> None:
    assert _posterior_run(1e9, TickClock(0.01), max_steps=60).mcmc["stopped_by"] == "step limit"
    done = _posterior_run(1e9, TickClock(0.01), walkers=16).mcmc
    assert done["stopped_by"] == "long enough" and done["converged"]


def test_emulator_is_not_built_past_its_share_of_the_time_limit() -> None:
    from brdfdb.fit.likelihood import Posterior

    model = get_model("blinn1977:classic")
    rng = np.random.default_rng(9)
    wi, wo = random_directions(120, rng)
    m = synthetic_measurement(model, {"kd": [0.3], "ks": [2.0], "n": 100.0}, wi, wo, 0.02, rng,
                              channels=Channels(names=("v",)))
    r = fit(m, model, FitOptions(uncertainty=False))
    problem = Problem(model, prepare_data(m), get_metric("l2"))
    x = np.array([e.value for e in r.estimates])
    sd = np.full(len(x), 0.01)
    # one Gram evaluation costs one tick (0.01 s) of the driven clock: 9 nodes + 8 checks = 0.17 s
    post = Posterior(problem, x)
    assert post.build_emulator(problem.layout.to_search(x), sd, rng, 0.02, budget_s=0.1,
                               clock=TickClock(0.01)).startswith("exact (9^1 emulator nodes would take")
    assert post.emulator is None
    post = Posterior(problem, x)
    assert post.build_emulator(problem.layout.to_search(x), sd, rng, 0.02, budget_s=1.0,
                               clock=TickClock(0.01)).startswith("Chebyshev-emulated")


def test_no_time_for_one_step_gives_laplace_intervals_and_says_so() -> None:
    """Under a clock where the walkers and a step cannot fit the limit the sampler does not start:
    the intervals are the Laplace approximation's, which for Lambert (a linear model, a normal
    posterior) agree with a sampled chain's (the reference) to a few percent of their width."""
    model = get_model("lambert1760:default")
    rng = np.random.default_rng(10)
    wi, wo = random_directions(200, rng)
    m = synthetic_measurement(model, {"kd": [0.3]}, wi, wo, 0.02, rng, channels=Channels(names=("v",)))
    runs = []
    for limit in (0.05, 1e9):
        r = fit(m, model, FitOptions(seed=3, uncertainty=False))
        problem = Problem(model, prepare_data(m), get_metric("l2"))
        x = np.array([e.value for e in r.estimates])
        sample_posterior(problem, r, x, np.random.default_rng(3), max_time_s=limit, noise="additive",
                         clock=TickClock(0.01))
        runs.append(r)
    quick, full = runs
    assert quick.mcmc["method"] == "laplace" and quick.mcmc["steps"] == 0 and quick.chain is None
    assert any(w.code == "mcmc-laplace" and w.text.startswith("MCMC not run: one step")
               for w in quick.warnings)
    assert full.mcmc["converged"] and "method" not in full.mcmc
    p, q = quick.estimates[0].percentiles, full.estimates[0].percentiles
    width = q["97.5"] - q["2.5"]
    for k in p:
        assert abs(p[k] - q[k]) < 0.05 * width, (k, p, q)
    assert quick.mcmc["noise"]["a_percentiles"]["16"] < quick.mcmc["noise"]["a"]


def test_ctrl_c_in_the_chain_raises_after_the_step_without_a_traceback(capfd, monkeypatch) -> None:
    """A SIGINT that lands while emcee evaluates the posterior: KeyboardInterrupt comes out of the
    fit, and nothing is printed (emcee's wrapper prints a traceback of any exception it sees)."""
    import os
    import signal

    from brdfdb.fit.likelihood import Posterior

    model = get_model("blinn1977:classic")
    rng = np.random.default_rng(4)
    wi, wo = random_directions(150, rng)
    m = synthetic_measurement(model, {"kd": [0.3], "ks": [2.0], "n": 100.0}, wi, wo, 0.02, rng,
                              channels=Channels(names=("v",)))
    calls = {"n": 0}
    original = Posterior.__call__

    def interrupted_on_the_fifth(self, theta):
        out = original(self, theta)
        calls["n"] += 1
        if calls["n"] == 5:  # after the posterior's own guard: the signal lands on its way back to emcee
            os.kill(os.getpid(), signal.SIGINT)
        return out

    monkeypatch.setattr(Posterior, "__call__", interrupted_on_the_fifth)
    with pytest.raises(KeyboardInterrupt):
        fit(m, model, FitOptions(seed=0))
    out, err = capfd.readouterr()
    assert "Traceback" not in err and "emcee" not in out + err, (out, err)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # put back
