"""The UTIA BRDF grid (Filip & Vavra 2014) and its values evaluated at any direction pair.

The UTIA anisotropic BRDF database samples theta_i, theta_o = 0, 15, ..., 75 deg and
phi_i, phi_o = 0, 7.5, ..., 352.5 deg (Filip & Vavra, "Template-Based Sampling of Anisotropic
BRDFs", Computer Graphics Forum 33(7), 2014). The files (:mod:`brdfdb.io.utia` reads them) store
one 288 x 288 image per channel: row 48 iti + ipi (the incidence), column 48 itv + ipv (the
outgoing direction), as in the database's loader (J. Filip's ``TBRDF.cpp``).

Between the nodes, values are interpolated as that loader's look-up does: linearly in each of
theta_i, phi_i, theta_o, phi_o (16 nodes), the azimuths periodic over 360 deg. Two deliberate
differences: beyond 75 deg the loader extrapolates linearly (its weights leave [0, 1] and can
drive a value below 0), where this evaluator holds the 75 deg value; and masked (invalid) nodes
never contribute, their weight shared among the valid ones (as the MERL trilinear look-up of
:mod:`brdfdb.tabulated.empirical` does), so a node without data is not read as 0.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from brdfdb.geometry import above_horizon, vector_to_spherical
from brdfdb.safemath import FloatArray

#: The database's grid (TBRDF.cpp: STEP_T 15, STEP_P 7.5, NTI = NTV = 6, NPI = NPV = 360 / 7.5).
STEP_THETA_DEG = 15.0
STEP_PHI_DEG = 7.5
N_THETA = 6
N_PHI = 48
SIDE = N_THETA * N_PHI  # 288 rows (incidences) and columns (outgoing directions)
N_SAMPLES = SIDE * SIDE  # 82,944

#: Pairs evaluated per block, to bound temporary memory (16 corners x C channels each).
EVAL_CHUNK = 65_536


def grid_angles() -> FloatArray:
    """(82944, 4) [theta_i, phi_i, theta_o, phi_o] radians, in the files' order (row, column)."""
    theta = np.radians(STEP_THETA_DEG * np.arange(N_THETA))
    phi = np.radians(STEP_PHI_DEG * np.arange(N_PHI))
    t, p = np.repeat(theta, N_PHI), np.tile(phi, N_THETA)  # index 48 * it + ip
    return np.column_stack([np.repeat(t, SIDE), np.repeat(p, SIDE), np.tile(t, SIDE), np.tile(p, SIDE)])


def grid_weights() -> FloatArray:
    """Relative solid angles of the outgoing cells (theta band of 15 deg around each node, 0 at
    the normal, times 7.5 deg of azimuth), mean 1, in the files' order."""
    half = np.radians(STEP_THETA_DEG / 2)
    theta = np.radians(STEP_THETA_DEG * np.arange(N_THETA))
    band = np.cos(np.maximum(theta - half, 0.0)) - np.cos(theta + half)
    w = np.tile(np.repeat(band, N_PHI), SIDE)
    return w / w.mean()


def _theta_nodes(theta: FloatArray) -> list[tuple[np.ndarray, FloatArray]]:
    """[(node index, weight)] x 2 of polar angles, held at the last node beyond 75 deg."""
    s = np.clip(np.degrees(theta) / STEP_THETA_DEG, 0.0, N_THETA - 1)
    i0 = np.minimum(s.astype(np.intp), N_THETA - 2)
    f = s - i0
    return [(i0, 1.0 - f), (i0 + 1, f)]


def _phi_nodes(phi: FloatArray) -> list[tuple[np.ndarray, FloatArray]]:
    """[(node index, weight)] x 2 of azimuths, periodic over 360 deg."""
    s = np.mod(np.degrees(phi), 360.0) / STEP_PHI_DEG
    i0 = np.floor(s).astype(np.intp)
    f = s - i0
    return [(np.mod(i0, N_PHI), 1.0 - f), (np.mod(i0 + 1, N_PHI), f)]


class UTIATable:
    """Values (82944, C) on the UTIA grid (in the files' order) with their (82944, C) validity,
    evaluated at arbitrary direction pairs (module docstring); 0 below the horizon."""

    def __init__(self, values: ArrayLike, valid: ArrayLike) -> None:
        self.values = np.asarray(values, dtype=np.float64)
        self.valid = np.asarray(valid, dtype=bool)

    def eval(self, wi: ArrayLike, wo: ArrayLike) -> FloatArray:
        wi = np.atleast_2d(np.asarray(wi, dtype=np.float64))
        wo = np.atleast_2d(np.asarray(wo, dtype=np.float64))
        out = np.zeros((wi.shape[0], self.values.shape[1]))
        for start in range(0, wi.shape[0], EVAL_CHUNK):
            sl = slice(start, start + EVAL_CHUNK)
            out[sl] = self._eval_block(wi[sl], wo[sl])
        return np.where(above_horizon(wi, wo)[:, None], out, 0.0)

    def _eval_block(self, wi: FloatArray, wo: FloatArray) -> FloatArray:
        (ti, pi_), (to, po) = vector_to_spherical(wi), vector_to_spherical(wo)
        num = np.zeros((wi.shape[0], self.values.shape[1]))
        den = np.zeros_like(num)
        for iti, wti in _theta_nodes(ti):
            for ipi, wpi in _phi_nodes(pi_):
                row = N_PHI * iti + ipi
                for itv, wtv in _theta_nodes(to):
                    for ipv, wpv in _phi_nodes(po):
                        k = SIDE * row + N_PHI * itv + ipv
                        w = (wti * wpi * wtv * wpv)[:, None] * self.valid[k]
                        num += w * self.values[k]
                        den += w
        return np.divide(num, den, out=np.zeros_like(num), where=den > 0)
