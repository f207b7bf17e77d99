"""Calibration of the planner's predictions on a material with known truth and known noise.

A Blinn-Phong (classic) material is made by :func:`brdfdb.fit.synthetic.synthetic_measurement`
(normal noise of sd SIGMA on f cos(theta_i): the fitter's additive l2 likelihood exactly; and
again with REL of f added, fitted with the ``mixed`` noise model) and fitted with emcee. The
planner's predicted posterior sd after K planned pairs is compared with

* the linear-Gaussian update (Sigma^-1 + J' J / sigma^2)^-1, computed here independently: Sigma
  the chain's own covariance in search coordinates (log10 n), J the analytic Jacobian of
  phi = f cos(theta_i), f = kd / pi + ks (N.H)^n, at the posterior mean, sigma the noise sd
  (additive: the chain's median sigma; mixed: sqrt(a^2 + (b f cos(theta_i))^2), the record's a, b);
* the posterior actually obtained by refitting with emcee after adding those K pairs, measured
  from the truth with the same noise (same seed every run).

Classic Blinn-Phong's ks has bounds [0, 1e6] sr^-1: a prior built from the search span (the
cause of a 99.9% predicted shrinkage of ks on blue_plastic) fails both comparisons.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from brdfdb.cli.main import main
from brdfdb.evaluation.data import prepare_data
from brdfdb.fit.synthetic import synthetic_measurement
from brdfdb.io import gonio_csv
from brdfdb.measurement import Measurement
from brdfdb.models import get_model
from brdfdb.plan.candidates import Candidates, hemisphere_grid
from brdfdb.plan.planner import Plan, plan
from brdfdb.plan.posterior import PlanPosterior, choose_fit, read_posterior
from brdfdb.safemath import FloatArray
from brdfdb.store import Store
from tests.directions import random_directions

MODEL = "blinn1977:classic"
TRUTH = {"kd": [0.3, 0.2, 0.1], "ks": [2.0, 2.0, 2.0], "n": 100.0}
#: Noise sd on f cos(theta_i) (the l2 residual), the same for the first and the planned samples.
SIGMA = 0.005
SAMPLES = 200
BUDGET = 12
#: The refit's posterior sd may differ from the prediction by this factor (emcee's own sampling
#: error of an sd, a different noise draw, and linearisation).
REFIT_FACTOR = 1.5


#: Relative noise on f of the ``mixed`` case (sd^2 = SIGMA^2 + (REL f cos(theta_i))^2 on phi).
REL = {"additive": 0.0, "mixed": 0.03}


def _measure(wi: FloatArray, wo: FloatArray, rng: np.random.Generator, name: str, noise: str) -> Measurement:
    return synthetic_measurement(get_model(MODEL), TRUTH, wi, wo, SIGMA, rng, name=name, rel_sigma=REL[noise])


def _fit(store: Path, m: Measurement, root: Path, noise: str) -> None:
    src = root / f"{m.name}.csv"
    src.write_bytes(gonio_csv.write(m))
    assert main(["ingest", "--store", str(store), str(src)]) == 0
    assert main(["fit", "--store", str(store), m.name, "--models", MODEL, "--noise", noise,
                 "--mcmc-time", "4", "--seed", "1"]) == 0


def _posterior(store: Path, name: str) -> tuple[PlanPosterior, FloatArray]:
    """The planning posterior and the chain's draws (M, P + 1) in search coordinates + sigma."""
    with Store(store, read_only=True) as s:
        m = s.load(name)
        rec = choose_fit(name, s.fits(name), MODEL)
        arrays = s.fit_arrays(rec["id"])
    post = read_posterior(name, rec, arrays, prepare_data(m).scales())
    flat = np.asarray(arrays["chain"], dtype=np.float64).reshape(-1, post.layout.size + 1)
    flat[:, -2] = np.log10(flat[:, -2])  # n, the last parameter, is searched as log10(n)
    return post, flat


@pytest.fixture(scope="module", params=["additive", "mixed"])
def calibration(request: pytest.FixtureRequest,
                tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    noise = request.param
    root = tmp_path_factory.mktemp(f"calibration-{noise}")
    store = root / "s.sqlite"
    rng = np.random.default_rng(11)
    wi, wo = random_directions(SAMPLES, rng, specular_share=0.3)
    first = _measure(wi, wo, rng, "cal", noise)
    _fit(store, first, root, noise)
    post, chain = _posterior(store, "cal")
    candidates = hemisphere_grid(60.0, 30.0, theta_step_deg=10.0)
    p = plan(post, candidates, BUDGET)
    cwi, cwo = p.chosen.directions()
    more = _measure(np.concatenate([wi, cwi]), np.concatenate([wo, cwo]), rng, "cal_more", noise)
    more.values[:SAMPLES] = first.values  # the first samples as they were; new noise on the K new
    _fit(store, more, root, noise)
    _, refit = _posterior(store, "cal_more")
    assert post.noise_kind == noise
    return {"post": post, "chain": chain, "plan": p, "refit": refit, "candidates": candidates}


def phi_jacobian(x: FloatArray, wi: FloatArray, wo: FloatArray) -> FloatArray:
    """d phi / d u (N, 3, 7) of classic Blinn-Phong under l2, u = (kd[3], ks[3], log10 n),
    by hand: phi_c = (kd_c / pi + ks_c h^n) cos(theta_i), h = N.H."""
    ks, n = x[3:6], x[6]  # phi is linear in kd: its derivative needs no kd
    hv = wi + wo
    h = np.clip(hv[:, 2] / np.linalg.norm(hv, axis=1), 1e-300, 1.0)
    c = wi[:, 2]
    lobe = h**n
    J = np.zeros((wi.shape[0], 3, 7))
    for ch in range(3):
        J[:, ch, ch] = c / np.pi
        J[:, ch, 3 + ch] = lobe * c
        J[:, ch, 6] = ks[ch] * lobe * np.log(h) * n * np.log(10.0) * c  # d/d log10 n
    return J


def _chain_prior(chain: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Mean (natural units) and covariance in search coordinates of a chain."""
    u = chain[:, :-1]
    mean = u.mean(axis=0)
    mean[-1] = 10.0 ** mean[-1]  # natural n for the Jacobian
    return mean, np.cov(u, rowvar=False)


def noise_sd(cal: dict, x: FloatArray, wi: FloatArray, wo: FloatArray) -> FloatArray:
    """Noise sd (N, 3) of phi: the chain's median sigma (additive), or sqrt(a^2 + (b f cos)^2)
    with the record's median a and b (mixed; docs/fitting.md), f the model at x."""
    post: PlanPosterior = cal["post"]
    if post.noise_kind == "additive":
        return np.full((wi.shape[0], 3), float(np.median(cal["chain"][:, -1])))
    noise = post.record["mcmc"]["noise"]
    a, b = noise["a_percentiles"]["50"], noise["b_percentiles"]["50"]
    f = get_model(MODEL).eval({"kd": x[:3], "ks": x[3:6], "n": float(x[6])}, wi, wo)
    return np.sqrt(a**2 + (b * f * wi[:, 2:3]) ** 2)


def test_predicted_shrinkage_is_the_linear_gaussian_update(calibration: dict) -> None:
    p: Plan = calibration["plan"]
    x, cov = _chain_prior(calibration["chain"])
    wi, wo = p.chosen.directions()
    J = (phi_jacobian(x, wi, wo) / noise_sd(calibration, x, wi, wo)[..., None]).reshape(-1, 7)
    after = np.linalg.inv(np.linalg.inv(cov) + J.T @ J)
    expected = np.sqrt(np.diag(after) / np.diag(cov))
    assert p.shrinkage == pytest.approx(expected, rel=0.05, abs=0.01)
    # ks near the mirror is measured: its interval narrows, though not 1000x (under mixed noise
    # only a few per cent: 3% of f dominates the noise at the highlight)
    assert np.all(p.shrinkage[3:6] < 0.99) and np.all(p.shrinkage[3:6] > 0.3)


def test_predicted_sd_matches_the_refit(calibration: dict) -> None:
    p: Plan = calibration["plan"]
    before = calibration["chain"][:, :-1].std(axis=0)
    refit = calibration["refit"][:, :-1].std(axis=0)
    predicted = p.shrinkage * before
    ratio = refit / predicted
    assert np.all(ratio < REFIT_FACTOR) and np.all(ratio > 1.0 / REFIT_FACTOR), ratio


def test_uncertainty_map_matches_the_linear_gaussian_answer(calibration: dict) -> None:
    """budget 0: each candidate's information 0.5 log det(I + J Sigma J' / sigma^2) and the
    predicted sd of f, against the same independent prior and Jacobian."""
    post: PlanPosterior = calibration["post"]
    c: Candidates = calibration["candidates"]
    p = plan(post, c, 0)
    x, cov = _chain_prior(calibration["chain"])
    wi, wo = c.directions()
    J = phi_jacobian(x, wi, wo)
    Z = J / noise_sd(calibration, x, wi, wo)[..., None]
    A = np.eye(3) + Z @ cov @ np.swapaxes(Z, 1, 2)
    gain = 0.5 * np.linalg.slogdet(A)[1]
    informative = gain > 0.01
    assert informative.sum() > 10
    assert p.map_gain[informative] == pytest.approx(gain[informative], rel=0.05)
    # sd of f = sd of phi / cos(theta_i); the map's is the sd over 24 draws (about 15% sampling
    # error each), so the median ratio is compared
    sd_f = np.sqrt(np.einsum("ncp,pq,ncq->nc", J, cov, J)).mean(axis=1) / wi[:, 2]
    assert np.median(p.map_sd / sd_f) == pytest.approx(1.0, abs=0.2)
