"""Phong 1975 (classic and Lewis-normalised): analytic cases, energy, reciprocity, frozen values."""

from __future__ import annotations

import mpmath
import numpy as np
import pytest

from brdfdb.errors import BrdfdbError
from brdfdb.geometry import mirror, spherical_to_vector
from brdfdb.models import get_model

CLASSIC = {"kd": np.array([0.1, 0.25, 0.5]), "ks": np.array([2.0, 1.0, 0.5]), "n": 25.0}
NORMALIZED = {"kd": np.array([0.1, 0.25, 0.5]), "ks": np.array([0.6, 0.5, 0.3]), "n": 25.0}


@pytest.mark.parametrize("key", ["phong1975:classic", "phong1975:normalized"])
def test_mirror_direction_is_the_peak(key: str, physics, rng) -> None:
    """At wo = mirror(wi), R.V = 1: f = kd/pi + ks (classic) or kd/pi + ks (n+2)/(2 pi)."""
    m = get_model(key)
    wi = physics.hemisphere(rng, 500)
    for n in (0.0, 1.0, 37.5, 1e4):
        params = {**(CLASSIC if "classic" in key else NORMALIZED), "n": n}
        scale = (n + 2) / (2 * np.pi) if m.variant == "normalized" else 1.0
        expected = params["kd"] / np.pi + params["ks"] * scale
        np.testing.assert_allclose(m.eval(params, wi, mirror(wi)), np.broadcast_to(expected, (500, 3)),
                                   rtol=1e-11)


def test_lobe_falls_as_cos_power_of_angle_from_mirror() -> None:
    """ks cos^n(alpha) at angle alpha from R in the plane of incidence (kd = 0)."""
    m = get_model("phong1975:classic")
    alpha = np.radians([0.0, 1.0, 5.0, 20.0, 40.0])
    wi = spherical_to_vector(np.radians(50.0), 0.0)
    wo = spherical_to_vector(np.radians(50.0) - alpha, np.pi)  # rotate R toward the normal
    f = m.eval({"kd": 0.0, "ks": 3.0, "n": 12.0}, np.broadcast_to(wi, wo.shape), wo)[:, 0]
    np.testing.assert_allclose(f, 3.0 * np.cos(alpha) ** 12, rtol=1e-12)


@pytest.mark.parametrize("key", ["phong1975:classic", "phong1975:normalized"])
def test_reciprocity(key: str, physics, rng) -> None:
    physics.assert_reciprocal(get_model(key), CLASSIC if "classic" in key else NORMALIZED, rng)


@pytest.mark.parametrize("n", [0.0, 1.0, 10.0, 100.0])
def test_normalized_albedo_is_ks_at_normal_incidence(n: float, physics, rng) -> None:
    """(n+2)/(2 pi) int cos^n(theta) cos(theta) dw = 1 exactly: the albedo is kd + ks."""
    mean, err = physics.directional_albedo(get_model("phong1975:normalized"),
                                           {"kd": 0.2, "ks": 0.8, "n": n}, [0.0, 0.0, 1.0], rng)
    assert abs(mean[0] - 1.0) <= 4 * err[0] + 1e-12


@pytest.mark.parametrize("n", [0.0, 1.0, 10.0, 100.0])
def test_normalized_conserves_energy(n: float, physics, rng) -> None:
    """With kd + ks = 1, the albedo stays <= 1 at every incidence (4 sigma Monte Carlo)."""
    m = get_model("phong1975:normalized")
    for wi in physics.hemisphere(rng, 8):
        for kd, ks in ((0.0, 1.0), (0.5, 0.5)):
            mean, err = physics.directional_albedo(m, {"kd": kd, "ks": ks, "n": n}, wi, rng, n=50_000)
            assert mean[0] <= 1.0 + 4 * err[0] + 1e-12


def test_classic_albedo_at_normal_incidence(physics, rng) -> None:
    """Classic lobe: albedo 2 pi ks / (n + 2) at normal incidence, not ks (not normalised)."""
    mean, err = physics.directional_albedo(get_model("phong1975:classic"),
                                           {"kd": 0.0, "ks": 4.0, "n": 6.0}, [0.0, 0.0, 1.0], rng)
    assert abs(mean[0] - 2 * np.pi * 4.0 / 8.0) <= 4 * err[0]


def test_n_zero_makes_the_lobe_constant(physics, rng) -> None:
    """0^0 = 1: at n = 0 the lobe is ks everywhere above the horizon, also where R.V <= 0."""
    m = get_model("phong1975:classic")
    wi, wo = physics.hemisphere(rng, 1000), physics.hemisphere(rng, 1000)
    np.testing.assert_allclose(m.eval({"kd": 0.0, "ks": 0.7, "n": 0.0}, wi, wo), 0.7, rtol=1e-15)


def test_cancellation_near_perpendicular_mirror() -> None:
    """theta_i = 30, theta_o = 60 deg in the plane of incidence: R.V is 0 up to rounding of the
    inputs; the value must match the exact R.V of the float inputs (mpmath), sign included."""
    m = get_model("phong1975:classic")
    wi, wo = spherical_to_vector(np.radians(30.0), 0.0), spherical_to_vector(np.radians(60.0), 0.0)
    with mpmath.workdps(50):
        x, y = [mpmath.mpf(float(v)) for v in wi], [mpmath.mpf(float(v)) for v in wo]
        exact = max(-x[0] * y[0] - x[1] * y[1] + x[2] * y[2], 0)
        expected = float(exact)
    f = m.eval({"kd": 0.0, "ks": 1.0, "n": 1.0}, wi, wo)[0]
    assert f == pytest.approx(expected, rel=1e-12, abs=0)


@pytest.mark.parametrize("key", ["phong1975:classic", "phong1975:normalized"])
def test_shapes_agree(key: str, physics, rng) -> None:
    physics.assert_shapes_agree(get_model(key), CLASSIC if "classic" in key else NORMALIZED, rng, 3)


def test_lobes_are_single_column_bases() -> None:
    m = get_model("phong1975:normalized")
    wi = spherical_to_vector(np.radians([10.0, 40.0, 80.0]), 0.0)
    wo = spherical_to_vector(np.radians([15.0, 30.0, 95.0]), np.pi)
    geom = m.prepare(wi, wo)
    lobes = m.lobes(NORMALIZED, geom)
    assert set(lobes) == {"kd", "ks"} and all(b.shape == (3, 1) for b in lobes.values())
    total = lobes["kd"] * NORMALIZED["kd"] + lobes["ks"] * NORMALIZED["ks"]
    np.testing.assert_allclose(total, m.eval(NORMALIZED, wi, wo), rtol=1e-14)
    assert np.all(total[2] == 0.0)  # below the horizon


def test_shared_exponent_refuses_per_channel_values() -> None:
    with pytest.raises(BrdfdbError, match="shared across channels"):
        get_model("phong1975:classic").eval({**CLASSIC, "n": [1.0, 2.0, 3.0]}, [0, 0, 1], [0, 0, 1])


def _angle_reference(params: dict, normalized: bool, sweep) -> list[list[str]]:
    """f from the angles themselves (an independent formula), 50-digit mpmath."""
    rows = []
    with mpmath.workdps(50):
        n = mpmath.mpf(params["n"])
        for ti, to, dphi in sweep:
            ti, to, dphi = (mpmath.radians(v) for v in (ti, to, dphi))
            cos_r = mpmath.cos(ti) * mpmath.cos(to) - mpmath.sin(ti) * mpmath.sin(to) * mpmath.cos(dphi)
            lobe = mpmath.power(max(cos_r, 0), n) * ((n + 2) / (2 * mpmath.pi) if normalized else 1)
            above = mpmath.cos(ti) > 0 and mpmath.cos(to) > 0
            rows.append([mpmath.nstr(kd / mpmath.pi + ks * lobe if above else 0, 17)
                         for kd, ks in zip(params["kd"], params["ks"], strict=True)])
    return rows


FROZEN = {
    "phong1975:classic": (CLASSIC, False, (
        (2.0318309886183791, 1.0795774715459477, 0.65915494309189534),
        (1.3958375828773571, 0.76158076867543668, 0.50015659165663984),
        (0.032176255601380313, 0.07975010503744829, 0.15924125983764565),
        (2.0318309886183791, 1.0795774715459477, 0.65915494309189534),
        (1.9948356091211911, 1.0610797817973537, 0.64990609821759835),
        (2.0318309886183791, 1.0795774715459477, 0.65915494309189534),
        (2.0318309886183791, 1.0795774715459477, 0.65915494309189534),
        (1.6612986221609809, 0.89431128831724857, 0.56652185147754579),
        (0.031830988618379069, 0.079577471545947668, 0.15915494309189534),
        (0.086696039722520049, 0.10700999709801816, 0.17287120586793058),
        (2.0318309886183791, 1.0795774715459477, 0.65915494309189534),
        (1.5094883911810804, 0.81840617282729832, 0.52856929373257066),
        (0.031903900861763806, 0.079613927667640037, 0.15917317115274152),
        (2.0318309886183791, 1.0795774715459477, 0.65915494309189534),
        (2.0013699899868178, 1.0643469722301671, 0.65153969343400503),
        (0.031830988618379155, 0.079577471545947711, 0.15915494309189536),
        (2.0318309886183791, 1.0795774715459477, 0.65915494309189534),
        (2.0318309886183791, 1.0795774715459477, 0.65915494309189534),
        (0.031830988618379069, 0.079577471545947668, 0.15915494309189534),
        (0, 0, 0),
    )),
    "phong1975:normalized": (NORMALIZED, True, (
        (2.6101410667070834, 2.2281692032865347, 1.4483099821362475),
        (1.7902469628970657, 1.5449241167781866, 1.0383629302312387),
        (0.032276091289330763, 0.079948390438407413, 0.15937749442737118),
        (2.6101410667070834, 2.2281692032865347, 1.4483099821362475),
        (2.5624482868069255, 2.1884252200364031, 1.4244635921861685),
        (2.6101410667070834, 2.2281692032865347, 1.4483099821362475),
        (2.6101410667070834, 2.2281692032865347, 1.4483099821362475),
        (2.1324673993595, 1.8301078138302152, 1.2094731484624558),
        (0.031830988618379069, 0.079577471545947668, 0.15915494309189534),
        (0.10256054571670831, 0.13851876912788871, 0.19451972164105996),
        (2.6101410667070834, 2.2281692032865347, 1.4483099821362475),
        (1.9367604751132743, 1.6670187102916937, 1.1116196863393429),
        (0.031924983804346531, 0.07965580086758722, 0.15920194068487907),
        (2.6101410667070834, 2.2281692032865347, 1.4483099821362475),
        (2.5708721168268831, 2.1954450783863678, 1.4286755071961474),
        (0.031830988618379179, 0.07957747154594776, 0.15915494309189539),
        (2.6101410667070834, 2.2281692032865347, 1.4483099821362475),
        (2.6101410667070834, 2.2281692032865347, 1.4483099821362475),
        (0.031830988618379069, 0.079577471545947668, 0.15915494309189534),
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
