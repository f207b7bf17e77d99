"""Closed-form bounded linear parameters against scipy's bounded least squares (reference)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from brdfdb.fit.projection import gram_sums, quad_cost, solve_bounded


@pytest.mark.parametrize("seed", range(30))
def test_bounded_solution_matches_scipy_lsq_linear(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n, k = 40, int(rng.integers(1, 4))
    bases = [rng.uniform(0, 1, (n, 1)) ** rng.uniform(0.5, 5) for _ in range(k)]
    target = rng.normal(0.0, 1.0, (n, 2)) + bases[0] * rng.uniform(-1, 2)
    omega = rng.uniform(0.1, 1.0, (n, 2))
    lo = tuple(0.0 for _ in range(k))
    hi = tuple(float(h) for h in rng.choice([np.inf, 0.5, 2.0], k))
    a = solve_bounded(gram_sums(bases, target, omega), lo, hi)
    for c in range(2):
        A = np.column_stack([b[:, 0] for b in bases]) * np.sqrt(omega[:, c:c + 1])
        ref = lsq_linear(A, target[:, c] * np.sqrt(omega[:, c]), bounds=(lo, hi), tol=1e-14)
        cost = np.sum((A @ a[c] - target[:, c] * np.sqrt(omega[:, c])) ** 2)
        assert cost <= 2 * ref.cost * (1 + 1e-9) + 1e-12


def test_gram_cost_equals_direct_sum_of_squares() -> None:
    rng = np.random.default_rng(1)
    bases = [rng.uniform(size=(50, 3)), rng.uniform(size=(50, 1))]
    target, omega = rng.normal(size=(50, 3)), rng.uniform(size=(50, 3))
    g = gram_sums(bases, target, omega)
    a = rng.uniform(size=(3, 2))
    direct = np.sum(omega * (target - bases[0] * a[:, 0] - bases[1] * a[:, 1]) ** 2, axis=0)
    np.testing.assert_allclose(quad_cost(g, a), direct, rtol=1e-10)


def test_a_basis_that_is_zero_everywhere_gets_coefficient_zero() -> None:
    """A lobe narrower than the sampling: no singular-matrix error, no NaN."""
    n = 20
    bases = [np.full((n, 1), 1 / np.pi), np.zeros((n, 1))]
    a = solve_bounded(gram_sums(bases, np.full((n, 1), 0.1), np.ones((n, 1))), (0.0, 0.0), (1.0, np.inf))
    assert np.all(np.isfinite(a))
    assert a[0, 0] == pytest.approx(0.1 * np.pi) and a[0, 1] == 0.0
