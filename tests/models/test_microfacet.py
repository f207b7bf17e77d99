"""The microfacet models' cached geometry: direct formulas, accuracy at the peak, masked pairs.

References: Walter et al. 2007 eq. (20) (the 1/(4 cos cos) denominator); Cook & Torrance 1982
(V-groove G / (cos cos)); the unit-vector identity 1 - cos_d = |wi - wo|^2 / (2 (2 + |wi + wo|)).
"""

from __future__ import annotations

import mpmath
import numpy as np
import paper_forms

from brdfdb.geometry import spherical_to_vector
from brdfdb.models.base import UniqueLut
from brdfdb.models.microfacet import MicrofacetGeometry
from brdfdb.models.reference import MpGeometry


def test_geometry_caches_agree_with_direct_formulas(physics, rng) -> None:
    wi, wo = physics.hemisphere(rng, 2000), physics.hemisphere(rng, 2000)
    g = MicrofacetGeometry(wi, wo)
    h = (wi + wo) / np.linalg.norm(wi + wo, axis=1, keepdims=True)
    np.testing.assert_allclose(g.tan2_h, (1 - h[:, 2] ** 2) / h[:, 2] ** 2, rtol=1e-9)
    np.testing.assert_allclose(g.cot_i, wi[:, 2] / np.hypot(wi[:, 0], wi[:, 1]), rtol=1e-14)
    np.testing.assert_allclose(g.one_minus_cos_d, 1 - np.einsum("ij,ij->i", wi, h), rtol=1e-8, atol=1e-15)
    vg = paper_forms.vgroove(paper_forms.angles(wi, wo))  # Cook & Torrance's G, from the paper
    np.testing.assert_allclose(g.vgroove_cc, vg / (wi[:, 2] * wo[:, 2]), rtol=1e-13)
    np.testing.assert_allclose(g.inv_4cc, 0.25 / (wi[:, 2] * wo[:, 2]), rtol=1e-15)


def test_tan2_h_keeps_relative_accuracy_at_the_specular_peak() -> None:
    """Near the mirror direction tan^2 theta_h ~ 1e-18: the unnormalised half vector keeps it to
    ~1e-15 relative (1 - cos^2 of the normalised one would be pure rounding noise)."""
    wi = spherical_to_vector(0.7, 0.0)
    wo = spherical_to_vector(0.7 + 2e-9, np.pi)
    g = MicrofacetGeometry(wi, wo)
    with mpmath.workdps(50):
        ref = MpGeometry.of(wi, wo).tan2_h
        assert abs(g.tan2_h[0] - ref) / ref <= 1e-14


def test_masked_pairs_are_neutral() -> None:
    """Below the horizon and wi = -wo: every cached term finite, the BRDF factors 0."""
    wi = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [1.0, 0.0, 0.0]])
    wo = np.array([[0.0, 0.0, -1.0], [-0.6, 0.0, -0.8], [-1.0, 0.0, 0.0]])
    g = MicrofacetGeometry(wi, wo)
    for arr in (g.tan2_h, g.tan2_i, g.cos_d_valid, g.one_minus_cos_d, g.vgroove_cc, g.inv_4cc):
        assert np.all(np.isfinite(arr))
    assert np.all(g.vgroove_cc == 0) and np.all(g.inv_4cc == 0) and np.all(g.diffuse_basis == 0)


def test_unique_lut_round_trip(rng) -> None:
    x = rng.integers(0, 50, 10_000).astype(float) / 7
    lut = UniqueLut.of(x)
    assert lut.inverse is not None and lut.values.size <= 50
    np.testing.assert_array_equal(lut.expand(lut.values), x)
    np.testing.assert_array_equal(lut.expand(np.stack([lut.values, 2 * lut.values]))[1], 2 * x)
    distinct = rng.random(1000)
    assert UniqueLut.of(distinct).inverse is None  # no repeats: no gather
