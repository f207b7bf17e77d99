"""Anisotropic fits recover alpha_u, alpha_v and the tangent rotation from Mitsuba 3 data.

Reference: Mitsuba 3 ``roughconductor`` (variant scalar_rgb) with ``alpha_u`` != ``alpha_v``, an
independent implementation. Mitsuba's tangent is its local +x; a sample mounted with its tangent
turned by r about +z is Mitsuba evaluated on the directions turned by -r (no rotation parameter
exists in the plugin, so the local frame is rotated instead). ``bsdf.eval`` returns f cos(theta_o),
divided out here. Index: gold at 548.6 nm from Johnson & Christy, Phys. Rev. B 6, 4370 (1972),
one band.

Data: a goniometer-like set, incidence 0-70 deg (10 deg steps) at four azimuths phi_i (0, 45, 90,
135 deg from the tangent), detector 0-80 deg (5 deg steps) at eight azimuths relative to the
plane of incidence; 1% multiplicative normal noise (seeded). Checks: rotation within 1 deg, alpha_u
and alpha_v within 2% (in the representation of the truth nearest the fit: (alpha_u, alpha_v, r)
and (alpha_v, alpha_u, r + pi/2) are the same BRDF). Seen (seed 7): rotation at most 0.08 deg
off, alphas within 0.5%. The rotation needs no scan of its own: the global stage (DIRECT) spans
its whole range [0, pi] with the other shape parameters.

Intervals (``test_intervals_cover_the_truth``), a coverage check as in
tests/fit/test_uncertainty.py: 100 synthetic sets of 150 random direction pairs from
heitz2014:ggx_schlick (itself checked against Mitsuba's roughconductor in
tests/models/test_heitz2014.py; Mitsuba has no Schlick conductor), additive normal noise 0.02 on
f cos(theta_i), fitted with the default noise model and the sampler's default limits. The 68%
interval must hold the truth (in its representation nearest the fit) in 54-82% of sets and the
95% interval in 88.5-100%: 3 binomial standard deviations at 100 sets. Seen (seeds 30,000-30,099):
62-67% and 92-98% for the six parameters, 3 chains short of convergence (at most 5 pass; each flagged
``mcmc-short``). Why not the conductor variant: with one band, ks, eta and kappa trade against
each other along a curved ridge, and 13 of 20 chains hit the sampler's time limit (flagged, never
silent); their intervals are not a calibration.
"""

from __future__ import annotations

import numpy as np
import pytest

from brdfdb.fit import FitOptions, fit
from brdfdb.fit.synthetic import synthetic_measurement
from brdfdb.geometry import directions_to_angles
from brdfdb.measurement import Channels, Measurement, SourceInfo
from brdfdb.models import get_model
from tests.directions import goniometer_pairs, random_directions
from tests.mitsuba_eval import mitsuba_f

mi = pytest.importorskip("mitsuba")

GOLD_JC = (0.43, 2.455)
NOISE = 0.01
ROTATION_TOL = np.radians(1.0)
ALPHA_RTOL = 0.02


@pytest.fixture(scope="module", autouse=True)
def _variant() -> None:
    mi.set_variant("scalar_rgb")






def measurement(dist: str, au: float, av: float, rotation: float, seed: int) -> Measurement:
    bsdf = mi.load_dict({"type": "roughconductor", "distribution": dist, "alpha_u": au, "alpha_v": av,
                         "eta": {"type": "rgb", "value": [GOLD_JC[0]] * 3},
                         "k": {"type": "rgb", "value": [GOLD_JC[1]] * 3}})
    wi, wo = goniometer_pairs()
    f = mitsuba_f(bsdf, wi, wo, rotation)[:, 1:2]
    f = f * (1 + NOISE * np.random.default_rng(seed).standard_normal(f.shape))
    return Measurement(name=f"mitsuba-aniso-{dist}", angles=directions_to_angles(wi, wo), values=f,
                       valid=np.ones(f.shape, dtype=bool), channels=Channels.spectral([548.6]),
                       source=SourceInfo(file_name="mitsuba roughconductor", format="synthetic"),
                       grid="scattered", weights=None)


def nearest_representation(au: float, av: float, rotation: float, fitted_rotation: float) -> tuple:
    """The truth written as (alpha_u, alpha_v, r) or (alpha_v, alpha_u, r + pi/2), with r moved by a
    multiple of pi to lie nearest the fitted rotation."""
    options = [(au, av, rotation), (av, au, rotation + np.pi / 2)]
    best = None
    for a, b, r in options:
        r = r + np.pi * np.round((fitted_rotation - r) / np.pi)
        if best is None or abs(r - fitted_rotation) < abs(best[2] - fitted_rotation):
            best = (a, b, r)
    return best


#: A clear anisotropy each way, a sharp lobe, and a mild one (alpha ratio 1.33).
SETS = [("ggx", 0.08, 0.25, np.radians(30.0)), ("beckmann", 0.3, 0.12, np.radians(112.0)),
        ("ggx", 0.02, 0.1, np.radians(70.0)), ("ggx", 0.15, 0.2, np.radians(10.0))]


@pytest.mark.parametrize(("dist", "au", "av", "rotation"), SETS, ids=[f"{s[0]}-{s[1]}-{s[2]}" for s in SETS])
def test_anisotropic_fit_recovers_roughness_and_rotation(dist: str, au: float, av: float,
                                                         rotation: float) -> None:
    m = measurement(dist, au, av, rotation, seed=7)
    r = fit(m, f"heitz2014:{dist}_conductor", FitOptions(bands="all", seed=0, uncertainty=False))
    p = r.params
    ta, tb, tr = nearest_representation(au, av, rotation, p["rotation"])
    assert abs(p["rotation"] - tr) <= ROTATION_TOL, (p, np.degrees(tr))
    assert p["alpha_u"] == pytest.approx(ta, rel=ALPHA_RTOL), p
    assert p["alpha_v"] == pytest.approx(tb, rel=ALPHA_RTOL), p


COVERAGE_SETS = 100
COVERAGE_TRUTH = {"kd": [0.3], "ks": [0.5], "alpha_u": 0.1, "alpha_v": 0.3, "rotation": 0.5, "F0": [0.05]}


@pytest.mark.slow
def test_intervals_cover_the_truth() -> None:
    model, params = get_model("heitz2014:ggx_schlick"), COVERAGE_TRUTH
    hits68, hits95, short = [], [], 0
    for s in range(COVERAGE_SETS):
        rng = np.random.default_rng(30_000 + s)
        wi, wo = random_directions(150, rng)
        m = synthetic_measurement(model, params, wi, wo, 0.02, rng, channels=Channels(names=("v",)))
        r = fit(m, model, FitOptions(seed=s))
        assert r.mcmc is not None
        if not r.mcmc["converged"]:
            short += 1
            assert "mcmc-short" in {w.code for w in r.warnings}, r.warnings
        ta, tb, tr = nearest_representation(0.1, 0.3, 0.5, r.params["rotation"])
        truth = {"kd": 0.3, "ks": 0.5, "alpha_u": ta, "alpha_v": tb, "rotation": tr, "F0": 0.05}
        hits68.append([e.percentiles["16"] <= truth[e.name] <= e.percentiles["84"] for e in r.estimates])
        hits95.append([e.percentiles["2.5"] <= truth[e.name] <= e.percentiles["97.5"] for e in r.estimates])
    cover68, cover95 = np.mean(hits68, axis=0), np.mean(hits95, axis=0)
    assert short <= 5, short
    assert np.all((cover68 >= 0.54) & (cover68 <= 0.82)), cover68
    assert np.all(cover95 >= 0.885), cover95
