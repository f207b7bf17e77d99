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
