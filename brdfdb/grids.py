"""Regular sampling grids of the hemisphere pair.

The MERL grid (Matusik et al., "A Data-Driven Reflectance Model", SIGGRAPH 2003) indexes
isotropic BRDFs by Rusinkiewicz angles: 90 theta_h bins spaced non-linearly
(index = sqrt(theta_h / (pi/2)) * 90), 90 linear theta_d bins over [0, pi/2) and 180 linear
phi_d bins over [0, pi) (reciprocity folds phi_d and phi_d + pi together). The flat index is
``phi_d_idx + 180 * (theta_d_idx + 90 * theta_h_idx)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from brdfdb.geometry import from_half_diff, to_half_diff
from brdfdb.safemath import FloatArray

MERL_THETA_H = 90
MERL_THETA_D = 90
MERL_PHI_D = 180
MERL_SHAPE = (MERL_THETA_H, MERL_THETA_D, MERL_PHI_D)
MERL_SIZE = MERL_THETA_H * MERL_THETA_D * MERL_PHI_D  # 1,458,000

#: The grids a tabulated file (RGL ``.bsdf``) can be evaluated on at ingest: ``native`` (the file's
#: incidence angles times a dense outgoing grid, :mod:`brdfdb.io.rgl`) or ``merl`` (above).
GRIDS = ("native", "merl")


def merl_bin_centres() -> tuple[FloatArray, FloatArray, FloatArray]:
    """The (theta_h, theta_d, phi_d) at the centre of every bin, each shaped MERL_SHAPE.

    Centres are taken in index space (index + 0.5), so that :func:`merl_index` of a centre is
    exactly its bin.
    """
    ih, jd, kd = np.meshgrid(
        np.arange(MERL_THETA_H), np.arange(MERL_THETA_D), np.arange(MERL_PHI_D), indexing="ij"
    )
    theta_h = ((ih + 0.5) / MERL_THETA_H) ** 2 * (np.pi / 2)
    theta_d = (jd + 0.5) / MERL_THETA_D * (np.pi / 2)
    phi_d = (kd + 0.5) / MERL_PHI_D * np.pi
    return theta_h, theta_d, phi_d


def merl_directions() -> tuple[FloatArray, FloatArray]:
    """(wi, wo), each (MERL_SIZE, 3), at the bin centres, in flat MERL index order (phi_h = 0)."""
    theta_h, theta_d, phi_d = (a.reshape(-1) for a in merl_bin_centres())
    return from_half_diff(theta_h, np.zeros_like(theta_h), theta_d, phi_d)


def merl_position(wi: ArrayLike, wo: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Continuous MERL grid coordinates (theta_h, theta_d, phi_d) of direction pairs, in bins:
    bin k spans [k, k + 1) on each axis (theta_h sqrt-spaced, phi_d folded into [0, pi) by
    reciprocity); not clipped to the grid."""
    theta_h, _, theta_d, phi_d = to_half_diff(wi, wo)
    u = np.sqrt(theta_h / (np.pi / 2)) * MERL_THETA_H
    v = theta_d / (np.pi / 2) * MERL_THETA_D
    w = np.mod(phi_d, np.pi) / np.pi * MERL_PHI_D  # reciprocity: phi_d and phi_d + pi are the same sample
    return u, v, w


def merl_index(wi: ArrayLike, wo: ArrayLike) -> np.ndarray:
    """Flat MERL index of each direction pair (nearest lower bin, as in MERL's lookup code)."""
    u, v, w = merl_position(wi, wo)
    ih = np.clip(np.floor(u), 0, MERL_THETA_H - 1)
    jd = np.clip(np.floor(v), 0, MERL_THETA_D - 1)
    kd = np.clip(np.floor(w), 0, MERL_PHI_D - 1)
    return (kd + MERL_PHI_D * (jd + MERL_THETA_D * ih)).astype(np.int64)


def merl_solid_angle_weights() -> FloatArray:
    """Relative solid-angle weight of each MERL bin (flat order), for regular-grid metrics.

    The measure of a bin in (theta_h, theta_d, phi_d) space is proportional to
    sin(theta_h) dtheta_h * sin(theta_d) dtheta_d * dphi_d (the Rusinkiewicz change of
    variables keeps the product measure up to a constant factor).
    """
    edges_h = (np.arange(MERL_THETA_H + 1) / MERL_THETA_H) ** 2 * (np.pi / 2)
    edges_d = np.arange(MERL_THETA_D + 1) / MERL_THETA_D * (np.pi / 2)
    w_h = np.cos(edges_h[:-1]) - np.cos(edges_h[1:])
    w_d = np.cos(edges_d[:-1]) - np.cos(edges_d[1:])
    w = w_h[:, None, None] * w_d[None, :, None] * np.ones(MERL_PHI_D)[None, None, :]
    return (w / w.mean()).reshape(-1)
