"""Blinn-Phong 1977 (classic and (n+8)/(8 pi)): analytic cases, energy, reciprocity, frozen values."""

from __future__ import annotations

import mpmath
import numpy as np
import pytest

from brdfdb.geometry import mirror, spherical_to_vector
from brdfdb.models import get_model

CLASSIC = {"kd": np.array([0.1, 0.25, 0.5]), "ks": np.array([2.0, 1.0, 0.5]), "n": 40.0}
NORMALIZED = {"kd": np.array([0.1, 0.25, 0.5]), "ks": np.array([0.6, 0.5, 0.3]), "n": 40.0}
KEYS = ["blinn1977:classic", "blinn1977:normalized"]


def _params(key: str) -> dict:
    return CLASSIC if key.endswith("classic") else NORMALIZED


def _normal_incidence_albedo_mp(n: float) -> float:
    """(n+8)/(8 pi) int cos^n(theta_h) cos(theta_o) dw_o at wi = N, where theta_h = theta_o / 2."""
    with mpmath.workdps(30):
        n_mp = mpmath.mpf(n)
        integrand = lambda t: mpmath.cos(t / 2) ** n_mp * mpmath.cos(t) * mpmath.sin(t)  # noqa: E731
        integral = mpmath.quad(integrand, [0, mpmath.pi / 2])
        return float(2 * mpmath.pi * (n_mp + 8) / (8 * mpmath.pi) * integral)


@pytest.mark.parametrize("key", KEYS)
def test_mirror_direction_is_the_peak(key: str, physics, rng) -> None:
    """At wo = mirror(wi), H = N: f = kd/pi + ks (classic) or kd/pi + ks (n+8)/(8 pi)."""
    m = get_model(key)
    wi = physics.hemisphere(rng, 500)
    for n in (0.0, 1.0, 37.5, 1e5):
        params = {**_params(key), "n": n}
        scale = (n + 8) / (8 * np.pi) if m.variant == "normalized" else 1.0
        expected = params["kd"] / np.pi + params["ks"] * scale
        np.testing.assert_allclose(m.eval(params, wi, mirror(wi)), np.broadcast_to(expected, (500, 3)),
                                   rtol=1e-11)


def test_lobe_is_cos_power_of_half_angle() -> None:
    """wi = N: H is halfway to wo, so f = ks cos^n(theta_o / 2) (kd = 0)."""
    theta_o = np.radians([0.0, 3.0, 20.0, 60.0, 85.0])
    wo = spherical_to_vector(theta_o, 0.4)
    f = get_model("blinn1977:classic").eval({"kd": 0.0, "ks": 2.5, "n": 30.0}, [0.0, 0.0, 1.0], wo)[:, 0]
    np.testing.assert_allclose(f, 2.5 * np.cos(theta_o / 2) ** 30, rtol=1e-12)


@pytest.mark.parametrize("key", KEYS)
def test_reciprocity(key: str, physics, rng) -> None:
    physics.assert_reciprocal(get_model(key), _params(key), rng)


@pytest.mark.parametrize("n", [0.0, 10.0, 300.0])
def test_normalized_albedo_at_normal_incidence(n: float, physics, rng) -> None:
    """Monte Carlo against the 1-D quadrature: 1 at n = 0, 1.0748 at n = 10 (the documented
    overshoot of the approximate (n+8)/(8 pi)), 1.006 at n = 300."""
    mean, err = physics.directional_albedo(get_model("blinn1977:normalized"),
                                           {"kd": 0.0, "ks": 1.0, "n": n}, [0.0, 0.0, 1.0], rng)
    assert abs(mean[0] - _normal_incidence_albedo_mp(n)) <= 4 * err[0] + 1e-12


def test_normalization_overshoot_is_bounded() -> None:
    """The docstring's claim: the normal-incidence albedo peaks near 1.075, never above 1.08."""
    values = [_normal_incidence_albedo_mp(n) for n in (2.0, 5.0, 8.0, 10.0, 12.0, 15.0, 30.0, 1e3)]
    assert 1.07 < max(values) < 1.08


@pytest.mark.parametrize("n", [0.0, 1.0, 10.0, 100.0])
def test_normalized_energy_within_documented_bound(n: float, physics, rng) -> None:
    """kd + ks = 1: albedo <= 1.08 at every incidence (the approximation's bound, see docstring)."""
    m = get_model("blinn1977:normalized")
    for wi in physics.hemisphere(rng, 8):
        for kd, ks in ((0.0, 1.0), (0.5, 0.5)):
            mean, err = physics.directional_albedo(m, {"kd": kd, "ks": ks, "n": n}, wi, rng, n=50_000)
            assert mean[0] <= 1.08 + 4 * err[0]


def test_zero_half_vector_is_finite_and_zero() -> None:
    """wo = -wi: H = 0; one direction is below the horizon, so f = 0 (also for n = 0)."""
    wi = spherical_to_vector(np.radians([0.0, 45.0, 90.0]), 0.3)
    for key in KEYS:
        f = get_model(key).eval({**_params(key), "n": 0.0}, wi, -wi)
        assert np.all(f == 0.0)


@pytest.mark.parametrize("key", KEYS)
def test_shapes_agree(key: str, physics, rng) -> None:
    physics.assert_shapes_agree(get_model(key), _params(key), rng, 3)


def _angle_reference(params: dict, normalized: bool, sweep) -> list[list[str]]:
    """f from the angles (an independent formula), 50 digits:
    cos theta_h = (cos ti + cos to) / sqrt(2 + 2 cos gamma), gamma the angle between wi and wo."""
    rows = []
    with mpmath.workdps(50):
        n = mpmath.mpf(params["n"])
        for ti, to, dphi in sweep:
            ti, to, dphi = (mpmath.radians(v) for v in (ti, to, dphi))
            cos_g = mpmath.cos(ti) * mpmath.cos(to) + mpmath.sin(ti) * mpmath.sin(to) * mpmath.cos(dphi)
            cos_h = (mpmath.cos(ti) + mpmath.cos(to)) / mpmath.sqrt(2 + 2 * cos_g)
            lobe = mpmath.power(cos_h, n) * ((n + 8) / (8 * mpmath.pi) if normalized else 1)
            above = mpmath.cos(ti) > 0 and mpmath.cos(to) > 0
            rows.append([mpmath.nstr(kd / mpmath.pi + ks * lobe if above else 0, 17)
                         for kd, ks in zip(params["kd"], params["ks"], strict=True)])
    return rows


FROZEN = {
    "blinn1977:classic": (CLASSIC, False, (
        (2.0318309886183791, 1.0795774715459477, 0.65915494309189534),
        (1.7489446218341189, 0.93813428815381758, 0.58843335139583029),
        (0.11609533036017934, 0.1217096424168478, 0.1802210285273454),
        (2.0318309886183791, 1.0795774715459477, 0.65915494309189534),
        (2.0168506478476631, 1.0720873011605897, 0.65540985789921634),
        (2.0318309886183791, 1.0795774715459477, 0.65915494309189534),
        (2.0318309886183791, 1.0795774715459477, 0.65915494309189534),
        (1.8428666377812976, 0.98509529612740696, 0.61191385538262498),
        (0.031832895967011881, 0.079578425220264074, 0.15915541992905354),
        (0.53161357451018675, 0.32946876449185151, 0.28410058956484726),
        (2.0318309886183791, 1.0795774715459477, 0.65915494309189534),
        (1.640756154047711, 0.88404005426061361, 0.56138623444922831),
        (0.064987976434195033, 0.09615596545385565, 0.16744419004584933),
        (2.0318309886183791, 1.0795774715459477, 0.65915494309189534),
        (1.9911642767241758, 1.059244115598846, 0.64898826511834452),
        (0.031920616684761892, 0.079622285579139079, 0.15917735010849104),
        (2.0318309886183791, 1.0795774715459477, 0.65915494309189534),
        (2.0318309886183791, 1.0795774715459477, 0.65915494309189534),
        (0.031832895967011881, 0.079578425220264074, 0.15915541992905354),
        (0, 0, 0),
    )),
    "blinn1977:normalized": (NORMALIZED, True, (
        (1.1777465788800254, 1.0345071300973197, 0.73211273822271852),
        (1.0156646298947464, 0.89943883927625381, 0.651071763730079),
        (0.080110900070911139, 0.11981073108972439, 0.18329489881816137),
        (1.1777465788800254, 1.0345071300973197, 0.73211273822271852),
        (1.1691634758617276, 1.0273545442487382, 0.72782118671356962),
        (1.1777465788800254, 1.0345071300973197, 0.73211273822271852),
        (1.1777465788800254, 1.0345071300973197, 0.73211273822271852),
        (1.0694779810660839, 0.94428329858570177, 0.67797843931574778),
        (0.031832081448646271, 0.079578382237837003, 0.15915548950702894),
        (0.31818531707573046, 0.3182060785937405, 0.30233210732057103),
        (1.1777465788800254, 1.0345071300973197, 0.73211273822271852),
        (0.95367720393326401, 0.84778265097501848, 0.62007805074933781),
        (0.050828543250508552, 0.095408767072722238, 0.16865372040796008),
        (1.1777465788800254, 1.0345071300973197, 0.73211273822271852),
        (1.1544462692979023, 1.0150902054455504, 0.72046258343165697),
        (0.03188234171767561, 0.079620265795361452, 0.15918061964154361),
        (1.1777465788800254, 1.0345071300973197, 0.73211273822271852),
        (1.1777465788800254, 1.0345071300973197, 0.73211273822271852),
        (0.031832081448646271, 0.079578382237837003, 0.15915548950702894),
        (0, 0, 0),
    )),
}


@pytest.mark.parametrize("key", sorted(FROZEN))
def test_frozen_angle_sweep(key: str, physics) -> None:
    """Values at 20 angle sets, frozen from the independent 50-digit angle formula above."""
    params, normalized, frozen = FROZEN[key]
    wi, wo = physics.sweep_directions()
    physics.check_frozen(get_model(key).eval(params, wi, wo), frozen,
                         lambda: _angle_reference(params, normalized, physics.angle_sweep_deg))


@pytest.mark.parametrize("key", sorted(FROZEN))
def test_frozen_values_are_the_angle_reference(key: str, physics) -> None:
    params, normalized, frozen = FROZEN[key]
    fresh = _angle_reference(params, normalized, physics.angle_sweep_deg)
    np.testing.assert_allclose(np.array(fresh, dtype=float), np.array(frozen, dtype=float), rtol=1e-15)
