"""The greedy design on cases with known answers (linear models, where the Fisher information
does not depend on the parameters and the D-optimal designs are textbook results)."""

from __future__ import annotations

import numpy as np
import pytest

from brdfdb.errors import BrdfdbError
from brdfdb.plan.design import greedy, shrinkage

X = np.linspace(-1.0, 1.0, 21)
#: A weak prior (sd 1e3 on every coefficient): the design is then the data's alone.
WEAK = 1e6


def polynomial_z(degree: int, noise_sd: float = 1.0) -> np.ndarray:
    """Whitened Jacobian (1 draw, N, 1 channel, P) of y = sum_k c_k x^k."""
    return (np.vander(X, degree + 1, increasing=True) / noise_sd)[None, :, None, :]


def test_straight_line_takes_both_ends() -> None:
    # y = a + b x on [-1, 1]: the D-optimal 2-point design is {-1, 1} (e.g. Atkinson, Donev &
    # Tobias, Optimum Experimental Designs, 2007, Sec. 11.2)
    d = greedy(polynomial_z(1), WEAK * np.eye(2), 2)
    assert sorted(X[d.order]) == [-1.0, 1.0]


def test_quadratic_takes_ends_and_centre() -> None:
    # y = a + b x + c x^2: the D-optimal 3-point design is {-1, 0, 1} (same reference; Kiefer's
    # equivalence theorem makes it optimal among all designs with 3 support points)
    d = greedy(polynomial_z(2), WEAK * np.eye(3), 3)
    assert sorted(X[d.order]) == [-1.0, 0.0, 1.0]


def test_cubic_is_near_the_best_subset() -> None:
    # degree 3: the D-optimal support is {+-1, +-1/sqrt(5)} (Guest 1958; Atkinson et al. 2007,
    # Sec. 11.4). Greedy choice is not exact here: it takes the ends, then the centre (as for
    # the quadratic), then -0.6, where the best 4-subset of the grid is {-1, -0.4, 0.5, 1}.
    # Checked against every 4-subset: it keeps the ends and reaches 46% of the best determinant
    # (seen: 0.590 of 1.286); a bound, so that a worse design fails.
    from itertools import combinations

    V = np.vander(X, 4, increasing=True)
    d = greedy(polynomial_z(3), WEAK * np.eye(4), 4)
    best = max(np.linalg.det(V[list(c)].T @ V[list(c)]) for c in combinations(range(X.size), 4))
    got = np.linalg.det(V[d.order].T @ V[d.order])
    assert {-1.0, 1.0} <= set(X[d.order])
    assert got >= 0.45 * best


def test_covariance_after_equals_the_direct_posterior(rng: np.random.Generator) -> None:
    # Woodbury updates against (Sigma^-1 + sum Z'Z)^-1 computed directly, 3 channels, 2 draws
    Z = rng.standard_normal((2, 30, 3, 4))
    A = rng.standard_normal((4, 4))
    cov = A @ A.T + np.eye(4)
    for objective, H in (("params", None), ("render", np.broadcast_to(np.eye(4), (2, 4, 4)))):
        d = greedy(Z, cov, 5, objective, H)
        for s in range(2):
            info = sum(Z[s, n].T @ Z[s, n] for n in d.order)
            direct = np.linalg.inv(np.linalg.inv(cov) + info)
            assert np.allclose(d.cov_after[s], direct, rtol=1e-9, atol=1e-12)
        assert len(set(d.order)) == 5  # no repeats
        assert np.all(np.diff(d.gains) <= 1e-12)  # greedy gains never grow (submodular)


def test_shrinkage_of_a_known_update() -> None:
    # one parameter, prior variance 1, one measurement of it with noise sd 1: variance 1/2
    d = greedy(np.ones((1, 1, 1, 1)), np.eye(1), 1)
    assert shrinkage(np.eye(1), d.cov_after) == pytest.approx([np.sqrt(0.5)])
    assert d.gains[0] == pytest.approx(np.log(2.0))


def test_budget_over_the_candidates_is_refused() -> None:
    with pytest.raises(BrdfdbError, match="budget of 22 is more than the 21"):
        greedy(polynomial_z(1), np.eye(2), 22)


def test_closed_form_small_matrices_match_numpy(rng: np.random.Generator) -> None:
    from brdfdb.plan.design import gram, small_inverse, small_logdet

    for c in (1, 2, 3, 4):
        X = rng.standard_normal((5, 7, c, 6))
        A = gram(X, X) + np.eye(c)
        assert np.allclose(A, X @ np.swapaxes(X, -1, -2) + np.eye(c), rtol=1e-13)
        assert np.allclose(small_inverse(A), np.linalg.inv(A), rtol=1e-10, atol=1e-13)
        assert np.allclose(small_logdet(A), np.linalg.slogdet(A)[1], rtol=1e-12)


def test_lazy_choice_is_the_plain_greedy_choice(rng: np.random.Generator) -> None:
    # the mean log det gain is submodular, so stale scores bound fresh ones and the lazy choice
    # takes exactly what scoring every candidate at every step takes
    from brdfdb.plan import design

    Z = rng.standard_normal((3, 600, 2, 5)) * rng.uniform(0.1, 3.0, (1, 600, 1, 1))
    cov = np.eye(5)
    old = design.LAZY_TOP
    try:
        design.LAZY_TOP = 16  # few re-scored per step: the bound check is exercised
        lazy = greedy(Z, cov, 25)
    finally:
        design.LAZY_TOP = old
    full = greedy(Z, cov, 25, lazy=False)
    assert lazy.order == full.order
    assert np.allclose(lazy.gains, full.gains, rtol=1e-12)


@pytest.mark.parametrize("channels", [1, 3])
def test_incremental_variance_choice_equals_recomputed(rng: np.random.Generator, channels: int) -> None:
    # the render/error choice from Z Sigma and Z Sigma H updated per choice: the same pairs, gains
    # and covariances as rescoring every candidate from the updated Sigma at every step
    Z = rng.standard_normal((3, 40, channels, 5))
    A = rng.standard_normal((5, 5))
    cov = A @ A.T + np.eye(5)
    G = rng.standard_normal((3, 7, 5))
    H = np.matmul(np.swapaxes(G, 1, 2), G)
    fast = greedy(Z, cov, 12, "render", H)
    slow = greedy(Z, cov, 12, "render", H, incremental=False)
    assert fast.order == slow.order
    assert np.allclose(fast.gains, slow.gains, rtol=1e-9, atol=1e-12)
    assert np.allclose(fast.cov_after, slow.cov_after, rtol=1e-9, atol=1e-12)
