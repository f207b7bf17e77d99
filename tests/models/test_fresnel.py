"""Fresnel reflectance: analytic special cases, limits and a 50-digit mpmath reference.

References: Born & Wolf, *Principles of Optics*, Sec. 1.5.2 and 14.2 (the textbook complex
form, evaluated by :func:`fresnel_conductor_mp`); Schlick 1994 eq. (15).
"""

from __future__ import annotations

import warnings

import mpmath
import numpy as np
import pytest

from brdfdb.models.fresnel import (
    arc_f0_max,
    arc_from_index,
    fresnel_conductor,
    fresnel_dielectric,
    fresnel_schlick,
    fresnel_schlick_1mc,
    index_from_arc,
    normal_incidence,
)
from brdfdb.models.reference import fresnel_conductor_mp

COS = np.array([0.0, 1e-12, 1e-8, 1e-3, 0.1, 0.3, 0.5, 1 / np.sqrt(2), 0.9, 0.999, 1.0])
INDICES = [(1.0, 0.0), (1.0 + 1e-6, 0.0), (1.5, 0.0), (10.0, 0.0), (0.2, 3.0), (0.05, 4.2),
           (1.0, 1e-6), (2.9, 3.1), (10.0, 20.0), (0.01, 0.0)]


def test_index_one_reflects_nothing() -> None:
    """eta = 1, kappa = 0: no interface, F = 0 exactly at every angle (grazing included)."""
    assert np.all(fresnel_conductor(COS, 1.0, 0.0) == 0.0)
    assert np.all(fresnel_dielectric(COS, 1.0) == 0.0)


@pytest.mark.parametrize(("eta", "kappa"), INDICES)
def test_normal_incidence(eta: float, kappa: float) -> None:
    """At c = 1: ((eta - 1)^2 + kappa^2) / ((eta + 1)^2 + kappa^2) (hand-derived: r_s = r_p)."""
    expected = ((eta - 1) ** 2 + kappa**2) / ((eta + 1) ** 2 + kappa**2)
    assert fresnel_conductor(1.0, eta, kappa) == pytest.approx(expected, rel=1e-13, abs=1e-300)
    assert normal_incidence(eta, kappa) == pytest.approx(expected, rel=1e-15, abs=1e-300)


@pytest.mark.parametrize(("eta", "kappa"), [ik for ik in INDICES if ik != (1.0, 0.0)])
def test_grazing_incidence_reflects_everything(eta: float, kappa: float) -> None:
    """F -> 1 as c -> 0 (1 - F is of order c / |sqrt(n^2 - 1)|)."""
    assert fresnel_conductor(0.0, eta, kappa) == pytest.approx(1.0, rel=1e-14)
    assert fresnel_conductor(1e-12, eta, kappa) == pytest.approx(1.0, abs=1e-8)
    assert fresnel_conductor(1e-12, eta, kappa) >= fresnel_conductor(1e-3, eta, kappa)


@pytest.mark.parametrize(("eta", "kappa"), INDICES)
def test_against_mpmath(eta: float, kappa: float) -> None:
    """Relative error <= 1e-12 against the textbook form at 50 digits (F > 1e-300)."""
    f = fresnel_conductor(COS, eta, kappa)
    with mpmath.workdps(50):
        for c, value in zip(COS, f, strict=True):
            ref = fresnel_conductor_mp(mpmath.mpf(float(c)), mpmath.mpf(eta), mpmath.mpf(kappa))
            if ref > 1e-300:
                assert abs(value - ref) / ref <= 1e-12, (c, value, ref)
            else:
                assert value == 0.0


def test_dielectric_is_snell_textbook_form() -> None:
    """Real eta: r_s = (c - eta ct)/(c + eta ct), r_p = (eta c - ct)/(eta c + ct), sin t = sin i / eta."""
    c = np.linspace(0.05, 1.0, 40)
    for eta in (1.33, 1.5, 2.4):
        ct = np.sqrt(1 - (1 - c * c) / eta**2)
        rs = ((c - eta * ct) / (c + eta * ct)) ** 2
        rp = ((eta * c - ct) / (eta * c + ct)) ** 2
        np.testing.assert_allclose(fresnel_dielectric(c, eta), (rs + rp) / 2, rtol=1e-12)
        np.testing.assert_allclose(fresnel_conductor(c, eta, 0.0), (rs + rp) / 2, rtol=1e-12)


def test_brewster_angle_zeroes_p() -> None:
    """At tan(theta) = eta, R_p = 0, so F = R_s / 2 (an independent check of the p term)."""
    eta = 1.5
    c = 1 / np.sqrt(1 + eta**2)
    ct = np.sqrt(1 - (1 - c * c) / eta**2)
    rs = ((c - eta * ct) / (c + eta * ct)) ** 2
    assert fresnel_dielectric(c, eta) == pytest.approx(rs / 2, rel=1e-12)


def test_bounded_and_broadcasting(rng) -> None:
    c = rng.random(500)
    eta, kappa = rng.uniform(0.01, 10, (3, 1)), rng.uniform(0, 20, (3, 1))
    f = fresnel_conductor(c[None, :], eta, kappa)
    assert f.shape == (3, 500)
    assert np.all((f >= 0) & (f <= 1))
    np.testing.assert_allclose(f[1], fresnel_conductor(c, eta[1, 0], kappa[1, 0]), rtol=1e-15)


def test_eta_below_one_total_internal_reflection() -> None:
    """A dielectric with eta < 1 reflects fully beyond the critical angle (sin = eta)."""
    eta = 0.5
    c_crit = np.sqrt(1 - eta**2)
    assert np.all(fresnel_dielectric(np.array([0.0, 0.3, c_crit * 0.999]), eta) == pytest.approx(1.0))
    assert fresnel_dielectric(1.0, eta) == pytest.approx(normal_incidence(eta), rel=1e-13)


def test_schlick_limits() -> None:
    c = COS
    np.testing.assert_array_equal(fresnel_schlick(c, 1.0), np.ones_like(c))
    np.testing.assert_allclose(fresnel_schlick(c, 0.0), (1 - c) ** 5, rtol=1e-15)
    assert fresnel_schlick(1.0, 0.04) == 0.04
    assert fresnel_schlick(0.0, 0.04) == 1.0
    np.testing.assert_allclose(fresnel_schlick_1mc(1 - c, 0.3), fresnel_schlick(c, 0.3), rtol=1e-14)


def test_no_warnings_on_edge_values() -> None:
    edge = np.array([-1.0, 0.0, 1e-300, 1.0, 2.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for eta, kappa in INDICES:
            f = fresnel_conductor(edge, eta, kappa)
            assert np.all(np.isfinite(f)) and np.all((f >= 0) & (f <= 1))
        fresnel_schlick(edge, 0.5)
        fresnel_dielectric(edge, 1.0)


# ---------------------------------------------------------------------------------------------
# The Fresnel curve's own coordinates: (F0, position along the arc of equal F0 in the box)

BOX = (0.01, 10.0, 20.0)  # eta_lo, eta_hi, kappa_hi: the conductor parameters' declared bounds


def test_arc_has_the_f0_it_is_named_by() -> None:
    """Every index on the arc of F0 reflects F0 at normal incidence (the circle's definition)."""
    f0, t = np.meshgrid(np.linspace(0.0, 0.995, 60), np.linspace(0.0, 1.0, 41), indexing="ij")
    eta, kappa = index_from_arc(f0, t, *BOX)
    inside = (eta > BOX[0]) & (eta < BOX[1]) & (kappa < BOX[2])  # not clipped against rounding
    np.testing.assert_allclose(normal_incidence(eta, kappa)[inside], f0[inside], rtol=1e-9, atol=1e-12)


def test_arc_stays_in_the_box_and_is_finite() -> None:
    """Any input, out of range included, gives an index inside the bounds (the fit relies on it)."""
    f0, t = np.meshgrid(np.linspace(-0.5, 1.5, 81), np.linspace(-1.0, 2.0, 61), indexing="ij")
    eta, kappa = index_from_arc(f0, t, *BOX)
    assert np.all(np.isfinite(eta)) and np.all(np.isfinite(kappa))
    assert np.all((eta >= BOX[0]) & (eta <= BOX[1]) & (kappa >= 0.0) & (kappa <= BOX[2]))


@pytest.mark.parametrize(("eta", "kappa"), [(0.2, 3.0), (0.43, 2.455), (0.143, 3.983), (1.5, 0.0),
                                            (2.5, 5.0), (10.0, 20.0), (0.01, 20.0), (10.0, 0.0),
                                            (1.0, 1e-3), (5.0, 19.0), (0.05, 0.5)])
def test_arc_round_trip(eta: float, kappa: float) -> None:
    """arc_from_index then index_from_arc gives the index back (the map is one-to-one on the box)."""
    f0, t = arc_from_index(eta, kappa, *BOX)
    assert 0.0 <= t <= 1.0
    back = index_from_arc(f0, t, *BOX)
    np.testing.assert_allclose(back, (eta, kappa), rtol=1e-7, atol=1e-9)


def test_arc_ends_lie_on_the_box() -> None:
    """t = 0 ends at eta_lo or kappa = 0 (eta < 1); t = 1 at eta_hi, kappa_hi or kappa = 0 (eta > 1)."""
    f0 = np.linspace(0.01, 0.99, 50)
    e0, k0 = index_from_arc(f0, 0.0, *BOX)
    e1, k1 = index_from_arc(f0, 1.0, *BOX)
    assert np.all(np.isclose(e0, BOX[0]) | (np.isclose(k0, 0.0, atol=1e-6) & (e0 < 1.0)))
    on_far_side = np.isclose(e1, BOX[1]) | np.isclose(k1, BOX[2])
    assert np.all(on_far_side | (np.isclose(k1, 0.0, atol=1e-6) & (e1 > 1.0)))


@pytest.mark.parametrize("box", [BOX, (0.2, 5.0, 8.0), (1.0, 3.0, 3.0)])
def test_arc_f0_max_and_round_trip_in_other_boxes(box: tuple[float, float, float]) -> None:
    """The largest F0 against a dense grid of the box, and the round trip on that grid."""
    eta, kappa = np.meshgrid(np.linspace(box[0], box[1], 801), np.linspace(0.0, box[2], 401))
    assert arc_f0_max(*box) == pytest.approx(float(normal_incidence(eta, kappa).max()), rel=1e-12)
    f0, t = arc_from_index(eta[::20, ::20], kappa[::20, ::20], *box)
    np.testing.assert_allclose(index_from_arc(f0, t, *box), (eta[::20, ::20], kappa[::20, ::20]),
                               rtol=1e-6, atol=1e-6)


def test_arc_refuses_a_box_it_cannot_cover() -> None:
    """eta_hi > kappa_hi: an arc of large F0 could leave the box in two pieces; refused, not wrong."""
    with pytest.raises(ValueError, match="eta_hi <= kappa_hi"):
        index_from_arc(0.9, 0.5, 0.5, 100.0, 5.0)
    with pytest.raises(ValueError, match="eta_hi <= kappa_hi"):
        arc_from_index(50.0, 1.0, 0.5, 100.0, 5.0)
