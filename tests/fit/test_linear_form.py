"""Models' LinearForm (grouped Gram sums, Cook-Torrance-Schlick reparameterisation) and the
independence move of the sampler: each checked against a direct computation."""

from __future__ import annotations

import emcee
import numpy as np
import pytest
from scipy.optimize import minimize

from brdfdb.fit import FitOptions, fit
from brdfdb.fit.objective import GroupedSums
from brdfdb.fit.projection import gram_sums, quad_cost, solve_constrained
from brdfdb.fit.synthetic import synthetic_measurement
from brdfdb.fit.uncertainty import independence_move
from brdfdb.measurement import Channels
from brdfdb.models import get_model
from brdfdb.models.tangent import canonical_rotation
from tests.directions import random_directions

FORMS = {
    "lambert1760:default": {"kd": [0.3, 0.5]},
    "phong1975:classic": {"kd": [0.3, 0.1], "ks": [2.0, 0.5], "n": 40.0},
    "phong1975:normalized": {"kd": [0.3, 0.1], "ks": [0.2, 0.5], "n": 0.0},
    "blinn1977:classic": {"kd": [0.3, 0.1], "ks": [2.0, 0.5], "n": 300.0},
    "blinn1977:normalized": {"kd": [0.3, 0.1], "ks": [0.2, 0.5], "n": 12.0},
    "cook_torrance1982:beckmann_schlick": {"kd": [0.3, 0.1], "ks": [0.5, 0.9], "m": 0.05, "F0": [0.04, 0.8]},
    "cook_torrance1982:walter_gaussian_schlick": {"kd": [0.3, 0.1], "ks": [0.5, 0.9], "m": 0.3,
                                                  "F0": [0.04, 0.8]},
    "walter2007:ggx_schlick": {"kd": [0.3, 0.1], "ks": [0.5, 0.9], "m": 0.2, "F0": [0.04, 0.8]},
    "heitz2014:ggx_schlick": {"kd": [0.3, 0.1], "ks": [0.5, 0.9], "alpha_u": 0.05, "alpha_v": 0.3,
                              "rotation": 0.6, "F0": [0.04, 0.8]},
    "heitz2014:beckmann_schlick": {"kd": [0.3, 0.1], "ks": [0.5, 0.9], "alpha_u": 0.4, "alpha_v": 0.02,
                                   "rotation": 2.0, "F0": [0.04, 0.8]},
}


def _expand(form, params):
    """Per-pair bases s_k(q_n) h_nk (N, K) of a form."""
    cols = []
    for k, s in enumerate(form.shapes(params, form.q)):
        s = np.broadcast_to(np.asarray(s, np.float64), form.q.shape)
        cols.append((s if form.inverse is None else s[form.inverse]) * form.h[:, k])
    return np.column_stack(cols)


@pytest.mark.parametrize("key", sorted(FORMS))
def test_form_reproduces_the_model_and_its_gram_sums(key: str) -> None:
    model, params = get_model(key), FORMS[key]
    rng = np.random.default_rng(3)
    wi, wo = random_directions(3000, rng)
    wi = np.vstack([wi, wi[:500]])  # repeated pairs: the grouping has something to group
    wo = np.vstack([wo, wo[:500]])
    geom = model.prepare(wi, wo)
    form = model.linear_form(geom)
    assert form is not None
    values = {k: np.asarray(v, np.float64) for k, v in params.items()}
    a = form.coefficients(values)  # (C, K)
    B = _expand(form, params)
    f_form = B @ a.T
    f_model = model.eval_prepared(params, geom)
    np.testing.assert_allclose(f_form, f_model, rtol=1e-11, atol=1e-300)
    back = form.to_params(a)
    for name in form.replaces:
        np.testing.assert_allclose(back[name], values[name], rtol=1e-12)
    y = f_model + rng.normal(0, 0.01, f_model.shape)
    omega = rng.uniform(0.5, 1.0, (wi.shape[0], 1)) * np.ones((1, 2))
    g = GroupedSums.of(form, y, omega).gram(form.shapes(params, form.q))
    ref = gram_sums([B[:, [k]] for k in range(B.shape[1])], y, omega)
    np.testing.assert_allclose(g.G, ref.G, rtol=1e-10)
    np.testing.assert_allclose(g.b, ref.b, rtol=1e-10)
    np.testing.assert_allclose(g.yy, ref.yy, rtol=1e-12)


@pytest.mark.parametrize("seed", range(20))
def test_constrained_solve_matches_slsqp(seed: int) -> None:
    """kd in [0, 1], a, b >= 0, a + b <= 1 (Cook-Torrance-Schlick's image of its bounds)."""
    rng = np.random.default_rng(seed)
    n = 60
    B = rng.uniform(0, 1, (n, 3)) ** rng.uniform(0.5, 4, 3)
    y = (B @ rng.uniform(-0.5, 1.5, 3))[:, None] + rng.normal(0, 0.1, (n, 1))
    g = gram_sums([B[:, [k]] for k in range(3)], y, np.ones((n, 1)))
    lo, hi, rows, lim = (0.0, 0.0, 0.0), (1.0, 1.0, 1.0), ((0.0, 1.0, 1.0),), (1.0,)
    a = solve_constrained(g, lo, hi, rows, lim)[0]
    assert np.all(a >= -1e-12) and np.all(a <= 1 + 1e-12) and a[1] + a[2] <= 1 + 1e-12

    def cost(v):
        return float(np.sum((B @ v - y[:, 0]) ** 2))

    ref = minimize(cost, np.full(3, 0.2), method="SLSQP", bounds=list(zip(lo, hi, strict=True)),
                   constraints=[{"type": "ineq", "fun": lambda v: 1.0 - v[1] - v[2]}],
                   options={"ftol": 1e-15, "maxiter": 500})
    assert quad_cost(g, a[None])[0] <= cost(ref.x) * (1 + 1e-9) + 1e-12


REPARAMETERISED = {
    "cook_torrance1982:beckmann_schlick": {"kd": [0.2, 0.05], "ks": [0.6, 0.3], "m": 0.15, "F0": [0.05, 0.3]},
    "heitz2014:ggx_schlick": {"kd": [0.2, 0.05], "ks": [0.6, 0.3], "alpha_u": 0.08, "alpha_v": 0.25,
                              "rotation": 1.1, "F0": [0.05, 0.3]},
}


def _shape(params: dict) -> dict[str, float]:
    """The shape parameters, an anisotropic lobe's written with its rotation in [0, pi/2)
    ((alpha_u, alpha_v, r) and (alpha_v, alpha_u, r + pi/2) are one BRDF)."""
    if "rotation" not in params:
        return {"m": params["m"]}
    au, av, r = canonical_rotation(params["alpha_u"], params["alpha_v"], params["rotation"])
    return {"alpha_u": au, "alpha_v": av, "rotation": r}


@pytest.mark.parametrize("key", sorted(REPARAMETERISED))
def test_reparameterised_schlick_reaches_the_original_optimum(key: str) -> None:
    """Searching the shape alone with (kd, ks F0, ks (1 - F0)) solved in closed form gives the
    optimum of the original search over the shape and F0 (error equal to 1e-6, or lower)."""
    model, truth = get_model(key), REPARAMETERISED[key]
    rng = np.random.default_rng(11)
    wi, wo = random_directions(4000, rng)
    m = synthetic_measurement(model, truth, wi, wo, 0.01, rng, channels=Channels(names=("a", "b")))
    new = fit(m, model, FitOptions(uncertainty=False))
    old = fit(m, model, FitOptions(uncertainty=False, linear_form=False))
    assert new.error <= old.error * (1 + 1e-6)
    assert old.error <= new.error * (1 + 1e-6)
    for name, value in _shape(new.params).items():
        assert value == pytest.approx(_shape(old.params)[name], rel=1e-3)
    np.testing.assert_allclose(new.params["F0"], old.params["F0"], rtol=1e-2, atol=1e-4)
    assert new.n_evals < old.n_evals


def test_independence_move_samples_its_target() -> None:
    """With the q-ratio in the acceptance the move leaves the target invariant: a proposal that is
    off-centre and too narrow still gives the target's mean and spread (a plain Metropolis ratio,
    without q, would give the proposal-weighted distribution instead)."""
    mu_t, sd_t = np.array([1.0, -2.0]), np.array([1.0, 0.5])

    def log_p(x):
        return -0.5 * np.sum(((x - mu_t) / sd_t) ** 2, axis=1)

    move = independence_move(mu_t + np.array([0.5, -0.25]), np.diag((0.7 * sd_t) ** 2))
    sampler = emcee.EnsembleSampler(16, 2, log_p, vectorize=True,
                                    moves=[(move, 0.7), (emcee.moves.StretchMove(), 0.3)])
    sampler.random_state = np.random.RandomState(1).get_state()
    sampler.run_mcmc(np.random.default_rng(2).normal(mu_t, sd_t, (16, 2)), 6000, progress=False)
    flat = sampler.get_chain(discard=500, flat=True)
    np.testing.assert_allclose(flat.mean(axis=0), mu_t, atol=0.05)
    np.testing.assert_allclose(flat.std(axis=0), sd_t, rtol=0.04)
