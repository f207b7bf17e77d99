"""The MERL grid: bin centres map back to their own bins; weights integrate the hemisphere pair."""

from __future__ import annotations

import numpy as np

from brdfdb.grids import MERL_SIZE, merl_directions, merl_index, merl_solid_angle_weights


def test_every_bin_centre_maps_to_its_own_index():
    wi, wo = merl_directions()
    assert wi.shape == (MERL_SIZE, 3)
    np.testing.assert_array_equal(merl_index(wi, wo), np.arange(MERL_SIZE))


def test_reciprocity_folds_phi_d():
    """Swapping wi and wo moves phi_d by pi, which the MERL grid folds into the same bin."""
    wi, wo = merl_directions()
    sel = slice(0, MERL_SIZE, 997)
    np.testing.assert_array_equal(merl_index(wo[sel], wi[sel]), merl_index(wi[sel], wo[sel]))


def test_weights_are_positive_and_normalised():
    w = merl_solid_angle_weights()
    assert w.shape == (MERL_SIZE,) and (w > 0).all()
    np.testing.assert_allclose(w.mean(), 1.0)
