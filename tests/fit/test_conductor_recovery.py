"""Conductor Fresnel fits recover eta and kappa from Mitsuba 3 ``roughconductor`` data.

Reference: Mitsuba 3 (variant scalar_rgb) as an independent implementation. ``bsdf.eval`` returns
f cos(theta_o), divided out here. The data is noise-free, on a goniometer-like set: incidence
0-70 deg in 10 deg steps, detector 0-80 deg in 2.5 deg steps in the plane of incidence and on six
azimuths off it. Optical constants: Johnson & Christy, "Optical constants of the noble metals",
Phys. Rev. B 6, 4370 (1972), at 548.6 nm (gold 0.43 + 2.455i, copper 1.02 + 2.577i; the
refractiveindex.info database's ``Au/nk/Johnson.yml`` and ``Cu/nk/Johnson.yml``); and Mitsuba's
own tabulated spectral data for ``'material': 'Au'`` and ``'Cu'`` as its RGB variant reduces them
to RGB eta and k (read back from the plugin).

Before the per-channel Fresnel scan (``brdfdb/fit/fresnel_scan.py``) every one of these sets
failed: eta and kappa on their bounds (0.01, 20) or far from the truth, errors 14 to 130,000
times the error at the true parameters; after it, every fit is within 0.93-0.99 of that error.

Tolerances. Mitsuba works in float32, so even the true parameters leave an error E_true of about
1e-7 of the signal: the fit must reach at most ``ERROR_FACTOR`` x E_true. eta and kappa must be
within ``PARAM_RTOL`` relative (plus ``PARAM_ATOL`` for values near 0, e.g. kappa = 0), and the
fitted Fresnel curve within ``CURVE_ATOL`` of the true one over theta_d in [0, 80] deg. On
noise-free data the curve determines both; on noisy data the second Fresnel direction (beyond F0)
is weakly determined (a second-order effect in 1/|n|), and the curve is what to compare: with
2% noise eta came back within 8% and kappa within 1%, the curve within 0.005, and the noisy-data
test checks the curve (``NOISY_CURVE_ATOL``) and that the error is no worse than the truth's.
"""

from __future__ import annotations

import numpy as np
import pytest

from brdfdb.evaluation.data import prepare_data
from brdfdb.evaluation.metrics import get_metric
from brdfdb.fit import FitOptions, fit
from brdfdb.fit.objective import Problem
from brdfdb.geometry import directions_to_angles, spherical_to_vector
from brdfdb.measurement import Channels, Measurement, SourceInfo
from brdfdb.models import get_model
from brdfdb.models.fresnel import fresnel_conductor
from tests.mitsuba_eval import mitsuba_f

mi = pytest.importorskip("mitsuba")

ERROR_FACTOR = 1.5
PARAM_RTOL = 0.01
PARAM_ATOL = 0.005
CURVE_ATOL = 1e-3

#: Johnson & Christy (1972), 548.6 nm.
GOLD_JC = (0.43, 2.455)
COPPER_JC = (1.02, 2.577)


@pytest.fixture(scope="module", autouse=True)
def _variant() -> None:
    mi.set_variant("scalar_rgb")


def goniometer_pairs() -> tuple[np.ndarray, np.ndarray]:
    theta_i = np.radians(np.arange(0.0, 71.0, 10.0))
    theta_o = np.radians(np.arange(0.0, 80.1, 2.5))
    dphi = np.radians([180.0, 172.0, 165.0, 155.0, 135.0, 90.0, 0.0])
    ti, to, dp = (a.ravel() for a in np.meshgrid(theta_i, theta_o, dphi, indexing="ij"))
    return spherical_to_vector(ti, np.zeros_like(ti)), spherical_to_vector(to, dp)


def _bsdf(dist: str, alpha: float, index: tuple[float, float] | str) -> object:
    spec = {"type": "roughconductor", "distribution": dist, "alpha": alpha}
    if isinstance(index, str):
        spec["material"] = index
    else:
        spec["eta"] = {"type": "rgb", "value": [index[0]] * 3}
        spec["k"] = {"type": "rgb", "value": [index[1]] * 3}
    return mi.load_dict(spec)




def mitsuba_index(bsdf: object) -> tuple[np.ndarray, np.ndarray]:
    """The plugin's own RGB eta and k (for a named material: its tabulated data reduced to RGB)."""
    params = mi.traverse(bsdf)
    return np.array(params["eta.value"], dtype=np.float64), np.array(params["k.value"], dtype=np.float64)


def measurement(dist: str, alpha: float, index: tuple[float, float] | str) -> tuple[Measurement, dict]:
    """Mitsuba data and the true parameters; a numeric index is one band, a named metal RGB."""
    bsdf = _bsdf(dist, alpha, index)
    wi, wo = goniometer_pairs()
    f = mitsuba_f(bsdf, wi, wo)
    eta, kappa = mitsuba_index(bsdf)
    if isinstance(index, str):
        channels = Channels.rgb()
    else:
        channels = Channels.spectral([548.6])
        f, eta, kappa = f[:, 1:2], eta[1:2], kappa[1:2]
    m = Measurement(name=f"mitsuba-{dist}-{alpha}-{index}", angles=directions_to_angles(wi, wo), values=f,
                    valid=np.ones(f.shape, dtype=bool), channels=channels,
                    source=SourceInfo(file_name="mitsuba roughconductor", format="synthetic"),
                    grid="scattered", weights=None)
    truth = {"kd": np.zeros(eta.size), "ks": np.ones(eta.size), "m": alpha, "eta": eta, "kappa": kappa}
    return m, truth


def bands_of(m: Measurement) -> str | None:
    return "all" if m.channels.wavelengths_nm is not None else None


def error_at(m: Measurement, model_key: str, params: dict, metric: str = "l2") -> float:
    """The fit's own metric at the given parameters (same data preparation as the fit)."""
    model = get_model(model_key)
    problem = Problem(model, prepare_data(m, bands_of(m)), get_metric(metric))
    x = np.array([params[e.param.name] if e.channel is None else params[e.param.name][e.channel]
                  for e in problem.layout.entries], dtype=np.float64)
    return problem.exact_error(x)


SETS = [
    ("ggx", 0.1, (0.2, 3.0)),
    ("ggx", 0.3, GOLD_JC),
    ("beckmann", 0.15, GOLD_JC),
    ("beckmann", 0.3, (0.27, 3.4)),
    ("ggx", 0.2, COPPER_JC),
    ("beckmann", 0.2, (2.5, 5.0)),
    ("ggx", 0.05, (1.5, 0.0)),
    ("ggx", 0.2, "Au"),
    ("beckmann", 0.1, "Cu"),
]


@pytest.mark.parametrize(("dist", "alpha", "index"), SETS, ids=[f"{d}-{a}-{i}" for d, a, i in SETS])
def test_conductor_fit_recovers_eta_kappa(dist: str, alpha: float, index: tuple[float, float] | str) -> None:
    m, truth = measurement(dist, alpha, index)
    key = f"walter2007:{dist}_conductor"
    result = fit(m, key, FitOptions(bands=bands_of(m), uncertainty=False, seed=0))
    model = get_model(key)
    for p in model.params:  # finite and inside the declared bounds
        v = np.atleast_1d(np.asarray(result.params[p.name], dtype=np.float64))
        assert np.all(np.isfinite(v)) and np.all((v >= p.lower) & (v <= p.upper)), (p.name, v)
    e_true = error_at(m, key, truth)
    assert result.error <= ERROR_FACTOR * e_true, (result.error, e_true, result.params)
    eta, kappa = np.asarray(result.params["eta"]), np.asarray(result.params["kappa"])
    np.testing.assert_allclose(eta, truth["eta"], rtol=PARAM_RTOL, atol=PARAM_ATOL)
    np.testing.assert_allclose(kappa, truth["kappa"], rtol=PARAM_RTOL, atol=PARAM_ATOL)
    assert result.params["m"] == pytest.approx(alpha, rel=1e-3)
    cos_d = np.cos(np.radians(np.linspace(0.0, 80.0, 81)))[None, :]
    fitted = np.asarray(result.params["ks"])[:, None] * fresnel_conductor(cos_d, eta[:, None], kappa[:, None])
    true = fresnel_conductor(cos_d, truth["eta"][:, None], truth["kappa"][:, None])
    assert np.max(np.abs(fitted - true)) <= CURVE_ATOL


#: With noise the fit must do at least as well as the true parameters (slack for convergence), and
#: the Fresnel curve (not eta and kappa: the second direction is weakly determined) must be close.
NOISY_ERROR_FACTOR = 1.001
NOISY_CURVE_ATOL = 0.01


@pytest.mark.parametrize(("dist", "alpha", "index"), [("ggx", 0.3, GOLD_JC), ("ggx", 0.2, COPPER_JC)])
def test_conductor_fit_on_noisy_data_finds_the_fresnel_curve(dist: str, alpha: float,
                                                              index: tuple[float, float]) -> None:
    """2% multiplicative noise (seeded). Before the scan: eta, kappa on (0.01, 20), curve 0.08-0.11
    off and an error above the truth's; after: curve within 0.005, error at or below the truth's."""
    m, truth = measurement(dist, alpha, index)
    rng = np.random.default_rng(3)
    noisy = m.values * (1 + 0.02 * rng.standard_normal(m.values.shape))
    m = Measurement(name=m.name, angles=m.angles, values=noisy, valid=m.valid, channels=m.channels,
                    source=m.source, grid=m.grid, weights=None)
    key = f"walter2007:{dist}_conductor"
    result = fit(m, key, FitOptions(bands=bands_of(m), uncertainty=False, seed=0))
    assert result.error <= NOISY_ERROR_FACTOR * error_at(m, key, truth)
    cos_d = np.cos(np.radians(np.linspace(0.0, 80.0, 81)))
    p = result.params
    fitted = p["ks"][0] * fresnel_conductor(cos_d, p["eta"][0], p["kappa"][0])
    assert np.max(np.abs(fitted - fresnel_conductor(cos_d, *index))) <= NOISY_CURVE_ATOL


@pytest.mark.parametrize("metric", ["log", "cbrt", "rel"])
def test_conductor_fit_recovers_eta_kappa_under_other_metrics(metric: str) -> None:
    """The scan uses the projection's (Gauss-Newton-weighted) sums; the result is the same truth."""
    m, truth = measurement("ggx", 0.3, GOLD_JC)
    key = "walter2007:ggx_conductor"
    result = fit(m, key, FitOptions(bands=bands_of(m), metric=metric, uncertainty=False, seed=0))
    assert result.error <= ERROR_FACTOR * error_at(m, key, truth, metric)
    np.testing.assert_allclose(result.params["eta"], truth["eta"], rtol=PARAM_RTOL, atol=PARAM_ATOL)
    np.testing.assert_allclose(result.params["kappa"], truth["kappa"], rtol=PARAM_RTOL, atol=PARAM_ATOL)


def test_conductor_fit_of_a_diffuse_surface_stays_finite_and_in_bounds() -> None:
    """Lambertian data (no lobe, nothing for eta or kappa to explain): the scan must not step out."""
    wi, wo = goniometer_pairs()
    f = np.full((len(wi), 3), 0.5 / np.pi)
    m = Measurement(name="lambert", angles=directions_to_angles(wi, wo), values=f,
                    valid=np.ones(f.shape, dtype=bool), channels=Channels.rgb(),
                    source=SourceInfo(file_name="constant", format="synthetic"), grid="scattered",
                    weights=None)
    result = fit(m, "walter2007:ggx_conductor", FitOptions(uncertainty=False))
    for p in get_model("walter2007:ggx_conductor").params:
        v = np.atleast_1d(np.asarray(result.params[p.name], dtype=np.float64))
        assert np.all(np.isfinite(v)) and np.all((v >= p.lower) & (v <= p.upper)), (p.name, v)
    assert result.error < 1e-3 * 0.5 / np.pi
