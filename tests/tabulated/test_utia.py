"""Tests of brdfdb.tabulated.utia: the UTIA grid and its interpolation between nodes.

The reference is a scalar transcription, here, of the look-up of the UTIA database's loader
(J. Filip's TBRDF.cpp ``lookup_brdf_val``, as in ALTA's data_utia and A. Sztrajman's
read_brdf.py): weights wti[1] = theta_i - 15 iti[0], wti[0] = 15 iti[1] - theta_i (normalised),
the same for the others, the azimuths' upper node wrapped from 48 to 0, and the value
Bd[isp*nr*nc + nc*(npi*iti + ipi) + npv*itv + ipv]. Inside 0-75 deg both must agree to round-off.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from brdfdb.geometry import spherical_to_vector
from brdfdb.tabulated import utia
from tests.io.aniso_brdf import aniso_ggx


def loader_lookup(bd: np.ndarray, theta_i: float, phi_i: float, theta_v: float, phi_v: float) -> list[float]:
    """TBRDF.cpp's lookup (degrees), on the flat (3 * 288 * 288) array bd."""
    step_t, step_p, nti, ntv, npi, npv = 15.0, 7.5, 6, 6, 48, 48
    def pair(x: float, step: float, n: int, periodic: bool) -> tuple[list[int], list[float]]:
        i0 = math.floor(x / step)
        i = [i0, i0 + 1]
        if not periodic and i0 > n - 2:
            i = [n - 2, n - 1]
        w = [step * i[1] - x, x - step * i[0]]
        s = w[0] + w[1]
        w = [w[0] / s, w[1] / s]
        if periodic and i[1] == n:
            i[1] = 0
        return i, w
    iti, wti = pair(theta_i, step_t, nti, False)
    itv, wtv = pair(theta_v, step_t, ntv, False)
    ipi, wpi = pair(phi_i, step_p, npi, True)
    ipv, wpv = pair(phi_v, step_p, npv, True)
    nc, nr = npv * ntv, npi * nti
    out = [0.0, 0.0, 0.0]
    for isp in range(3):
        for i in range(2):
            for j in range(2):
                for k in range(2):
                    for m in range(2):
                        out[isp] += (bd[isp * nr * nc + nc * (npi * iti[i] + ipi[k]) + npv * itv[j] + ipv[m]]
                                     * wti[i] * wtv[j] * wpi[k] * wpv[m])
    return out


@pytest.fixture(scope="module")
def table() -> tuple[utia.UTIATable, np.ndarray]:
    angles = utia.grid_angles()
    wi = spherical_to_vector(angles[:, 0], angles[:, 1])
    wo = spherical_to_vector(angles[:, 2], angles[:, 3])
    values = aniso_ggx()(wi, wo)
    return utia.UTIATable(values, np.ones(values.shape, bool)), values.T.reshape(-1).copy()


def test_grid_order_and_weights() -> None:
    a = np.degrees(utia.grid_angles())
    k = 288 * (48 * 1 + 2) + 48 * 3 + 5  # row 50: theta_i 15, phi_i 15; column 149: theta_o 45, phi_o 37.5
    np.testing.assert_allclose(a[k], [15.0, 15.0, 45.0, 37.5])
    w = utia.grid_weights()
    assert w.shape == (82_944,) and w.min() > 0 and w.mean() == pytest.approx(1.0)


def test_nodes_are_reproduced(table) -> None:
    t, _ = table
    a = utia.grid_angles()[::97]
    wi, wo = spherical_to_vector(a[:, 0], a[:, 1]), spherical_to_vector(a[:, 2], a[:, 3])
    np.testing.assert_allclose(t.eval(wi, wo), t.values[::97], rtol=1e-12)


def test_between_nodes_as_the_loader_interpolates(table, rng) -> None:
    t, bd = table
    deg = np.column_stack([rng.uniform(0, 75, 300), rng.uniform(0, 360, 300), rng.uniform(0, 75, 300),
                           rng.uniform(0, 360, 300)])
    r = np.radians(deg)
    ours = t.eval(spherical_to_vector(r[:, 0], r[:, 1]), spherical_to_vector(r[:, 2], r[:, 3]))
    ref = np.array([loader_lookup(bd, *d) for d in deg])
    np.testing.assert_allclose(ours, ref, rtol=1e-9)


def test_beyond_75_degrees_holds_the_last_node_and_masked_nodes_never_count(table) -> None:
    t, _ = table
    wi = spherical_to_vector(np.radians([85.0]), np.radians([30.0]))
    wo = spherical_to_vector(np.radians([40.0]), np.radians([200.0]))
    at75 = t.eval(spherical_to_vector(np.radians([75.0]), np.radians([30.0])), wo)
    np.testing.assert_allclose(t.eval(wi, wo), at75, rtol=1e-12)
    valid = np.ones(t.values.shape, bool)
    valid[:, 1] = False  # no G anywhere
    masked = utia.UTIATable(t.values, valid).eval(wi, wo)
    assert masked[0, 1] == 0.0 and masked[0, 0] == pytest.approx(at75[0, 0])
    below = spherical_to_vector(np.radians([100.0]), np.radians([0.0]))
    assert np.all(t.eval(below, wo) == 0.0)
