"""Random direction pairs for synthetic measurements (:mod:`brdfdb.fit.synthetic`): the tests'
sampler, half of the outgoing directions near the mirror direction so that sharp lobes are seen."""

from __future__ import annotations

import numpy as np

from brdfdb.defaults import MAX_THETA_DEG
from brdfdb.geometry import mirror, normalize, spherical_to_vector

#: Largest polar angle of generated directions (degrees): inside the fitter's default cut.
SYNTHETIC_MAX_THETA_DEG = MAX_THETA_DEG - 1.0


def random_directions(n: int, rng: np.random.Generator, specular_share: float = 0.5,
                      max_theta_deg: float = SYNTHETIC_MAX_THETA_DEG) -> tuple[np.ndarray, np.ndarray]:
    """n direction pairs: wi uniform in solid angle up to max_theta; a share of wo placed close
    to the mirror direction (offsets log-uniform from 1e-4 to 0.5 rad) so sharp lobes are seen.
    """
    cmin = np.cos(np.radians(max_theta_deg))
    def uniform(k: int) -> np.ndarray:
        return spherical_to_vector(np.arccos(rng.uniform(cmin, 1.0, k)), rng.uniform(0, 2 * np.pi, k))

    wi = uniform(n)
    wo = uniform(n)
    k = round(specular_share * n)
    if k:
        peak = mirror(wi[:k])
        offset = 10.0 ** rng.uniform(-4, np.log10(0.5), k)
        perp = normalize(np.cross(peak, rng.standard_normal((k, 3))))
        cand = normalize(peak * np.cos(offset)[:, None] + perp * np.sin(offset)[:, None])
        ok = cand[:, 2] >= cmin
        wo[:k][ok] = cand[ok]
    return wi, wo


#: A goniometer's detector azimuths relative to the plane of incidence (degrees): dense near the
#: mirror side (180), then across and back.
DETECTOR_DPHI_DEG = (180.0, 170.0, 160.0, 145.0, 120.0, 90.0, 45.0, 0.0)


def goniometer_pairs(theta_i_deg: tuple[float, ...] = tuple(np.arange(0.0, 71.0, 10.0)),
                     phi_i_deg: tuple[float, ...] = (0.0, 45.0, 90.0, 135.0),
                     theta_o_step_deg: float = 5.0) -> tuple[np.ndarray, np.ndarray]:
    """A goniometer-like set for anisotropic data: every incidence theta_i at every light azimuth
    phi_i (from the tangent), the detector from 0 to 80 deg at each of DETECTOR_DPHI_DEG."""
    theta_o = np.radians(np.arange(0.0, 80.0 + 1e-9, theta_o_step_deg))
    ti, pi_, to, dp = (a.ravel() for a in np.meshgrid(np.radians(theta_i_deg), np.radians(phi_i_deg), theta_o,
                                                      np.radians(DETECTOR_DPHI_DEG), indexing="ij"))
    return spherical_to_vector(ti, pi_), spherical_to_vector(to, pi_ + dp)
