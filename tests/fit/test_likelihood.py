"""brdfdb/fit/likelihood.py on its own: the noise models, the posterior's formula and support,
and the Chebyshev emulator of the Gram sums.

References, each independent of the code under test:
- the noise that :func:`brdfdb.fit.synthetic.synthetic_measurement` put into the data (its sigma
  on f cos(theta_i) and rel_sigma on f, what the noise models estimate as a and b);
- the log-likelihood written out from the module docstring, log L = -n/2 (E^2 / sigma^2) -
  n log sigma, with E computed here from the residuals (Ngan et al. 2005's cosine-weighted L2);
- numpy's own Chebyshev interpolation (``numpy.polynomial.chebyshev.chebinterpolate``, first-kind
  points like the emulator's) and the exactness of interpolation at n nodes for polynomials of
  degree below n.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.polynomial import chebyshev

from brdfdb.errors import BrdfdbError
from brdfdb.evaluation.data import prepare_data
from brdfdb.evaluation.metrics import get_metric
from brdfdb.fit.likelihood import (
    EMULATOR_TOL,
    ChebyshevEmulator,
    NoiseModel,
    Posterior,
    check_noise,
    fit_noise,
)
from brdfdb.fit.objective import Problem
from brdfdb.fit.synthetic import synthetic_measurement
from brdfdb.models import get_model
from tests.directions import random_directions

LAMBERT = {"kd": [0.2, 0.4, 0.6]}
BLINN = {"kd": [0.1, 0.2, 0.3], "ks": [0.4, 0.4, 0.4], "n": 40.0}


def _vector(problem: Problem, params: dict) -> np.ndarray:
    """The layout's natural-unit vector of a parameter dict (per-channel lists by channel)."""
    return np.array([params[e.param.name][e.channel] if e.channel is not None else params[e.param.name]
                     for e in problem.layout.entries], dtype=np.float64)


def _problem(key: str, params: dict, sigma: float, rel_sigma: float = 0.0, n: int = 4000,
             seed: int = 3) -> tuple[Problem, np.ndarray]:
    model = get_model(key)
    rng = np.random.default_rng(seed)
    wi, wo = random_directions(n, rng)
    m = synthetic_measurement(model, params, wi, wo, sigma, rng, rel_sigma=rel_sigma)
    problem = Problem(model, prepare_data(m, weighting="unit"), get_metric("l2"))
    return problem, _vector(problem, params)


def _l2_error(problem: Problem, x: np.ndarray) -> float:
    """sqrt(sum w ((f - y) cos ti)^2 / sum w) over the valid entries, from the model's own eval."""
    d = problem.data
    f = problem.model.eval(problem.layout.to_params(x), d.wi, d.wo)
    w = d.w[:, None] * d.valid
    r = (f - d.y) * d.cos_i[:, None]
    return float(np.sqrt(np.sum(w * r * r) / np.sum(w)))


# --- noise models -----------------------------------------------------------------------------

def test_additive_noise_is_recovered_and_kept_by_auto() -> None:
    """Pure additive noise sigma on f cos(theta_i): a is sigma, and auto keeps the additive model."""
    sigma = 0.01
    problem, x = _problem("lambert", LAMBERT, sigma)
    model, shape = fit_noise(problem, x, "auto", np.random.default_rng(0))
    assert (model.kind, model.b, shape) == ("additive", 0.0, None)
    assert model.a == pytest.approx(sigma, rel=0.05)
    assert model.chosen_by == "auto (mixed gains less than 0.5 ln n)"
    assert model.delta_loglik <= 0.5 * np.log(problem.data.y.size)


def test_proportional_noise_is_recovered_as_mixed() -> None:
    """rel_sigma on f plus a floor sigma on f cos(theta_i): auto picks mixed, and b comes back as
    the relative noise, a as the floor. Both within 15%: their ratio is searched on a grid 0.1
    decade apart (half a step is 10^0.05 = 1.12), and 12,000 entries add about 2% of statistics.
    The floor is set where it shows: Lambert's g = f cos(theta_i) is at least 0.012 here, so
    b g >= 6e-4, and a floor much below that is not determined by the data."""
    sigma, rel = 1e-3, 0.05
    problem, x = _problem("lambert", LAMBERT, sigma, rel_sigma=rel)
    model, shape = fit_noise(problem, x, "auto", np.random.default_rng(0))
    assert model.kind == "mixed" and model.chosen_by == "auto (mixed gains more than 0.5 ln n)"
    assert model.b == pytest.approx(rel, rel=0.15)
    assert model.a == pytest.approx(sigma, rel=0.15)
    assert model.delta_loglik > 0.5 * np.log(problem.data.y.size)
    assert shape is not None and shape.shape == problem.data.y.shape


def test_additive_on_request_and_mixed_on_request() -> None:
    problem, x = _problem("lambert", LAMBERT, 0.01)
    additive, _ = fit_noise(problem, x, "additive", np.random.default_rng(0))
    assert additive.chosen_by == "--noise additive" and additive.a == pytest.approx(_l2_error(problem, x))
    mixed, shape = fit_noise(problem, x, "mixed", np.random.default_rng(0))
    assert mixed.kind == "mixed" and mixed.chosen_by == "--noise mixed" and shape is not None


def test_the_mixed_model_s_weights_are_its_inverse_variances() -> None:
    """sigma^2 = a^2 + (b g)^2 = (b g_rms)^2 (10^(2 r) + (g / g_rms)^2), r = log10(a / (b g_rms)):
    the shape is the inverse of the bracket."""
    g = np.array([[0.0, 0.5], [1.0, 2.0]])
    mixed = NoiseModel("mixed", a=0.02, b=0.1, g_rms=1.0, log10_ratio=np.log10(0.02 / 0.1),
                       delta_loglik=10.0, chosen_by="test")
    expected = (0.1 * 1.0) ** 2 / (0.02**2 + (0.1 * g) ** 2)
    np.testing.assert_allclose(mixed.inverse_variance_shape(g), expected, rtol=1e-13)
    assert NoiseModel("additive", 0.02, 0.0, 1.0, np.inf, 0.0, "test").inverse_variance_shape(g) is None


def test_unknown_noise_models_are_refused_naming_the_known_ones() -> None:
    assert check_noise("mixed") == "mixed"
    known = "auto, additive, mixed"
    with pytest.raises(BrdfdbError, match=rf"^unknown noise model 'gaussian'; choose one of {known}$"):
        check_noise("gaussian")


# --- the posterior ----------------------------------------------------------------------------

def test_the_log_posterior_is_the_docstring_s_formula() -> None:
    """log p = -n/2 (E^2 / sigma^2 + ln sigma^2) inside the support, E the L2 error at x."""
    problem, x = _problem("blinn-phong", BLINN, 0.01, n=1500)
    post = Posterior(problem, x)
    theta = np.append(problem.layout.to_search(x), np.log10(0.012))[None]
    e2, n = _l2_error(problem, x) ** 2, int(np.count_nonzero(problem.data.valid))
    expected = -0.5 * n * (e2 / 0.012**2 + np.log(0.012**2))
    assert post.n_eff == n
    assert post(theta)[0] == pytest.approx(expected, rel=1e-9)


def test_outside_the_support_is_minus_infinity_and_never_nan() -> None:
    problem, x = _problem("blinn-phong", BLINN, 0.01, n=1500)
    post = Posterior(problem, x)
    inside = np.append(problem.layout.to_search(x), post.s_lo + 1.0)
    rows = [inside.copy() for _ in range(5)]
    rows[1][-1] = post.s_hi + 0.1  # sigma above its prior
    rows[2][-1] = post.s_lo - 0.1  # and below
    rows[3][0] = post.hi[0] + 1.0  # a parameter beyond its bound
    rows[4][:] = np.nan
    lp = post(np.array(rows))
    assert np.isfinite(lp[0]) and np.all(lp[1:] == -np.inf)


def test_the_emulated_likelihood_matches_the_exact_one_in_its_box() -> None:
    """Blinn-Phong has one shape parameter (n): its Gram sums are emulated, and inside the box
    the log-likelihood differs from the exact one by less than the emulator's tolerance."""
    problem, x = _problem("blinn-phong", BLINN, 0.01, n=1500)
    post = Posterior(problem, x)
    u = problem.layout.to_search(x)
    sd = np.full(u.size, 0.01)
    sigma = _l2_error(problem, x)
    how = post.build_emulator(u, sd, np.random.default_rng(1), sigma)
    assert how.startswith("Chebyshev-emulated Gram sums, ") and post.emulator is not None
    (i_n,) = post.searched
    xs = np.repeat(x[None], 7, axis=0)
    xs[:, i_n] = x[i_n] * 10.0 ** np.linspace(-0.05, 0.05, 7)  # inside +-8 sd of 0.01 decade
    emulated = post.e2(xs)
    exact = np.array([_l2_error(problem, xi) ** 2 for xi in xs])
    assert np.max(0.5 * post.n_eff * np.abs(emulated - exact) / sigma**2) <= EMULATOR_TOL


# --- the Chebyshev emulator -------------------------------------------------------------------

def test_interpolation_is_exact_for_polynomials_below_the_node_count() -> None:
    a, b = np.array([-0.5]), np.array([2.0])

    def cubic(u: np.ndarray) -> np.ndarray:
        return np.array([1 + 2 * u[0] - 3 * u[0] ** 3, u[0] ** 2])

    emu = ChebyshevEmulator.fit(cubic, a, b, 9)
    us = np.linspace(-0.5, 2.0, 13)[:, None]
    np.testing.assert_allclose(emu(us), np.array([cubic(u) for u in us]), rtol=1e-12, atol=1e-12)


def test_two_dimensions_are_the_tensor_product() -> None:
    a, b = np.array([0.0, -1.0]), np.array([1.0, 3.0])

    def poly(u: np.ndarray) -> np.ndarray:
        return np.array([u[0] ** 2 * u[1] - u[1] ** 3 + 1.0])

    emu = ChebyshevEmulator.fit(poly, a, b, 7)
    us = np.random.default_rng(0).uniform(a, b, size=(20, 2))
    np.testing.assert_allclose(emu(us)[:, 0], [poly(u)[0] for u in us], rtol=1e-12, atol=1e-12)
    assert emu.contains(np.array([[0.5, 0.0], [1.5, 0.0], [0.5, -2.0]])).tolist() == [True, False, False]


def test_a_smooth_function_is_numpy_s_chebyshev_interpolant() -> None:
    """exp on [0, 2] with 9 nodes: the same interpolant numpy builds (chebinterpolate)."""
    emu = ChebyshevEmulator.fit(lambda u: np.exp(u), np.array([0.0]), np.array([2.0]), 9)
    reference = chebyshev.Chebyshev(chebyshev.chebinterpolate(lambda t: np.exp(t + 1.0), 8), domain=[0, 2])
    us = np.linspace(0.0, 2.0, 17)
    np.testing.assert_allclose(emu(us[:, None])[:, 0], reference(us), rtol=1e-13)


def test_a_function_not_finite_somewhere_gives_no_emulator_and_constants_stay_constant() -> None:
    assert ChebyshevEmulator.fit(lambda u: None if u[0] > 0.5 else np.ones(2), np.array([0.0]),
                                 np.array([1.0]), 5) is None
    const = ChebyshevEmulator.constant_of(np.array([1.0, 2.0]))
    np.testing.assert_array_equal(const(np.zeros((3, 0))), [[1.0, 2.0]] * 3)
