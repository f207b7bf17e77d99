"""The sampler's own estimators: autocorrelation time, frozen walkers, the adapted proposal."""

from __future__ import annotations

import warnings

import emcee
import numpy as np

from brdfdb.fit.uncertainty import TAU_WALKERS, _adapted, _burn_and_tau, integrated_time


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
