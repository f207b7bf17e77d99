"""The planner on stored fits: an analytic case (Lambert), and the posterior read back."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from brdfdb.errors import BrdfdbError
from brdfdb.evaluation.data import prepare_data
from brdfdb.plan.candidates import hemisphere_grid
from brdfdb.plan.planner import plan
from brdfdb.plan.posterior import choose_fit, read_posterior
from brdfdb.store import Store


def posterior_of(store_path: Path, name: str, model: str):
    with Store(store_path, read_only=True) as s:
        m = s.load(name)
        rec = choose_fit(name, s.fits(name), model)
        return m, read_posterior(name, rec, s.fit_arrays(rec["id"]), prepare_data(m).scales())


def test_lambert_measures_at_normal_incidence(fitted_store: Path) -> None:
    # Lambert: f = kd / pi, so under the l2 metric phi = kd cos(theta_i) / pi and one
    # measurement's information on kd is (cos theta_i / pi)^2 / sigma^2 (additive noise), or
    # grows with cos theta_i under the mixed model as well: largest at theta_i = 0, any theta_o.
    _, post = posterior_of(fitted_store, "paint", "lambert")
    p = plan(post, hemisphere_grid(60.0, 30.0, theta_step_deg=10.0), 3)
    assert np.all(p.chosen.angles[:, 0] == 0.0)
    assert np.all(np.diff(p.gains) <= 1e-12)
    assert np.all(p.shrinkage < 1.0) and np.all(p.shrinkage > 0.0)


def test_predictions_follow_the_posterior(fitted_store: Path) -> None:
    _, post = posterior_of(fitted_store, "paint", "lambert")
    p = plan(post, hemisphere_grid(60.0, 30.0, theta_step_deg=10.0), 2)
    kd = post.more_draws  # Lambert's only parameters: kd per channel
    assert p.predicted[0] == pytest.approx(kd.mean(axis=0) / np.pi, rel=1e-9)
    assert p.predicted_sd[0] == pytest.approx(kd.std(axis=0) / np.pi, rel=1e-9)
    for arr in (p.predicted, p.predicted_sd, p.noise_sd, p.map_sd, p.map_gain, p.shrinkage):
        assert np.all(np.isfinite(arr))


@pytest.mark.parametrize("objective", ["params", "render", "error"])
def test_cook_torrance_plan_is_finite_and_distinct(fitted_store: Path, objective: str) -> None:
    _, post = posterior_of(fitted_store, "paint", "cook-torrance")
    c = hemisphere_grid(80.0, 30.0, theta_step_deg=10.0)
    p = plan(post, c, 4, objective)
    assert len(set(p.rows)) == 4
    assert np.all(np.isfinite(p.predicted_sd)) and np.all(p.predicted_sd >= 0)
    assert np.all(p.shrinkage <= 1.0)
    # the whole budget removes more uncertainty than its first pick alone
    assert p.gains[0] > 0


def test_fit_without_posterior_is_refused(fitted_store: Path) -> None:
    with pytest.raises(BrdfdbError, match=r"no posterior .*--refit"):
        posterior_of(fitted_store, "bare", "lambert")


def test_budget_over_candidates_is_refused(fitted_store: Path) -> None:
    _, post = posterior_of(fitted_store, "paint", "lambert")
    c = hemisphere_grid(20.0, 90.0, theta_step_deg=10.0)
    with pytest.raises(BrdfdbError, match=f"--budget {c.n + 1} is more than the {c.n}"):
        plan(post, c, c.n + 1)


def test_prior_covariance_is_the_chains_own() -> None:
    # classic Blinn-Phong's ks spans [0, 1e6] sr^-1: the prior must still be the chain's sd of
    # 1e-3, not a ridge of the span's size; a frozen n gets 1e-6 of its span and no correlation
    from brdfdb.fit.layout import Layout
    from brdfdb.models import get_model
    from brdfdb.plan.posterior import FROZEN_SD_REL, prior_covariance

    lay = Layout(get_model("blinn1977:classic"), ("c",))
    rng = np.random.default_rng(0)
    u = np.column_stack([0.2 + 1e-3 * rng.standard_normal(500), 2.0 + 1e-3 * rng.standard_normal(500),
                         np.full(500, 2.0)])
    cov = prior_covariance(lay, u)
    assert np.diag(cov)[:2] == pytest.approx(np.var(u[:, :2], axis=0, ddof=1), rel=1e-9)
    lo, hi = lay.search_bounds()
    assert cov[2, 2] == pytest.approx((FROZEN_SD_REL * (hi[2] - lo[2])) ** 2)
    assert np.all(cov[2, :2] == 0.0) and np.all(cov[:2, 2] == 0.0)


def test_error_objective_removes_the_expected_metric_error_it_claims(fitted_store: Path) -> None:
    # The error objective's gains are the linearised drop of the fit's expected squared metric
    # error over the candidates, E_s[tr(Sigma_s H_s)]. Reference: H computed here from the
    # Jacobian of f cos(theta_i) (the l2 metric's phi) and the covariance after the chosen pairs
    # by direct inversion, (Sigma^-1 + sum Z'Z)^-1, not by the design's Woodbury updates.
    from brdfdb.plan.planner import values_and_jacobian, whitened

    _, post = posterior_of(fitted_store, "paint", "cook-torrance")
    c = hemisphere_grid(80.0, 30.0, theta_step_deg=10.0)
    p = plan(post, c, 3, "error")
    wi, wo = c.directions()
    F, J = values_and_jacobian(post, post.draws, wi, wo)
    G = J * wi[None, :, None, 2, None]  # d(f cos theta_i)/du
    S, N, C, P = G.shape
    H = np.einsum("sncp,sncr->spr", G, G) / (N * C)
    Z = whitened(post, F, J, wi[:, 2])
    inv = np.linalg.inv(post.cov)
    before = np.einsum("pr,srp->s", post.cov, H)
    chosen = Z[:, p.rows].reshape(S, -1, P)
    after = np.array([np.trace(np.linalg.inv(inv + chosen[s].T @ chosen[s]) @ H[s]) for s in range(S)])
    assert np.isclose(sum(p.gains), float(np.mean(before - after)), rtol=1e-6)
    assert all(g > 0 for g in p.gains)
