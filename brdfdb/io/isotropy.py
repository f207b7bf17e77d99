"""Whether scattered samples (a goniometer CSV, an ASTM file) are isotropic, from the samples.

Formats that fix their geometry say so themselves (MERL is isotropic; RGL by its phi_i grid;
UTIA is anisotropic). A file of free direction pairs does not, so the readers decide here:

- all incidences at one azimuth (normal incidence aside, where phi_i means nothing): nothing in
  the data can show anisotropy, so it is taken as isotropic (basis ``sampling``);
- several incidence azimuths: samples that an isotropic BRDF could not tell apart (the same
  theta_i, theta_o and phi_o - phi_i) but measured at different phi_i are compared; the data is
  anisotropic if they differ by more than :data:`ANISOTROPIC_SPREAD` (basis ``values``);
- several incidence azimuths and no such samples: nothing says isotropic, so the data is kept
  4D as anisotropic (basis ``sampling``).
"""

from __future__ import annotations

import numpy as np

from brdfdb.safemath import FloatArray

#: Angles closer than this (radians; 1e-4 deg is far below any goniometer's resolution and far
#: above the round-off of degrees written as text) are the same angle.
SAME_ANGLE_RAD = np.radians(1e-4)

#: Polar angles below this (radians) have no azimuth: normal incidence or exit.
NO_AZIMUTH_RAD = np.radians(1e-3)

#: Median relative spread (max - min over mean) of values at equal isotropic coordinates beyond
#: which the data is anisotropic. Goniometer noise of a few percent gives spreads of a few
#: percent; brushed metals and satins differ by factors across the tangent.
ANISOTROPIC_SPREAD = 0.10

#: Values below this (sr^-1) are not compared relatively: their spread is noise, not shape.
VALUE_FLOOR = 1e-6


def decide(angles: FloatArray, values: FloatArray, valid: np.ndarray) -> tuple[bool, str]:
    """(isotropic, basis) of (N, 4) angles with (N, C) values and validity (module docstring).

    The usual file (one incidence azimuth) is answered with one float array of N keys and two
    masks, no copy of the samples: readers of large text files keep their memory bound.
    """
    rows = np.asarray(valid, dtype=bool).all(axis=1)
    rows &= angles[:, 0] > NO_AZIMUTH_RAD
    keys = _angle_keys(angles[:, 1])
    lo = np.min(keys, where=rows, initial=np.inf)
    hi = np.max(keys, where=rows, initial=-np.inf)
    if not hi > lo:  # also no usable row at all
        return True, "sampling"
    a, v = angles[rows], np.asarray(values)[rows].mean(axis=1)
    spreads = _spreads(a, v, keys[rows])
    if spreads.size == 0:
        return False, "sampling"
    return bool(np.median(spreads) <= ANISOTROPIC_SPREAD), "values"


def _angle_keys(phi: FloatArray) -> FloatArray:
    """Whole-number keys (as floats) of azimuths on a circle: 2 pi apart the same, one new array."""
    keys = np.mod(phi, 2 * np.pi)
    keys /= SAME_ANGLE_RAD
    np.rint(keys, out=keys)
    keys[keys == np.rint(2 * np.pi / SAME_ANGLE_RAD)] = 0.0
    return keys


def _spreads(a: FloatArray, v: FloatArray, phi_i: FloatArray) -> FloatArray:
    """Relative spread of the values of each group of samples with equal (theta_i, theta_o,
    phi_o - phi_i) measured at more than one phi_i."""
    dphi = np.where(a[:, 2] > NO_AZIMUTH_RAD, a[:, 3] - a[:, 1], 0.0)
    keys = np.column_stack([np.rint(a[:, 0] / SAME_ANGLE_RAD), np.rint(a[:, 2] / SAME_ANGLE_RAD),
                            _angle_keys(dphi)]).astype(np.int64)
    _, group, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    group = group.reshape(-1)
    order = np.argsort(group, kind="stable")
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    g_v, g_phi = v[order], phi_i[order]
    hi, lo = np.maximum.reduceat(g_v, starts), np.minimum.reduceat(g_v, starts)
    several_phi = np.maximum.reduceat(g_phi, starts) != np.minimum.reduceat(g_phi, starts)
    mean = np.add.reduceat(g_v, starts) / counts
    use = several_phi & (mean > VALUE_FLOOR)
    return (hi[use] - lo[use]) / mean[use]
