"""A known anisotropic BRDF for the reader tests: a Lambertian base plus an anisotropic GGX lobe.

Written here, independent of brdfdb.models, so that the readers' tests depend on no model:
Walter et al. 2007 microfacet reflection f = kd / pi + ks D(h) G2 / (4 cos_i cos_o) (no Fresnel)
with the anisotropic GGX distribution and Smith height-correlated masking of Heitz 2014
("Understanding the Masking-Shadowing Function", Eqs. 85 and 99 for GGX), the roughness
alpha_x along the tangent (+x) and alpha_y across it. It is mirror symmetric in x and in y, so
RGL files of symmetry 1, 2 and 4 may tabulate it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

KD = np.array([0.20, 0.12, 0.05])
KS = np.array([0.80, 0.70, 0.60])
ALPHA_X, ALPHA_Y = 0.15, 0.45


def _lambda(w: np.ndarray, ax: float, ay: float) -> np.ndarray:
    """Smith's Lambda for anisotropic GGX (Heitz 2014, Eq. 86 with alpha_o)."""
    z2 = np.maximum(w[:, 2] ** 2, 1e-300)
    a2_tan2 = (ax**2 * w[:, 0] ** 2 + ay**2 * w[:, 1] ** 2) / z2
    return 0.5 * (np.sqrt(1.0 + a2_tan2) - 1.0)


def aniso_ggx(ax: float = ALPHA_X, ay: float = ALPHA_Y, kd: np.ndarray = KD,
              ks: np.ndarray = KS) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """f(wi, wo) -> (N, 3) in sr^-1 for unit vectors (N, 3); 0 below the horizon."""
    def f(wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
        wi, wo = np.atleast_2d(wi), np.atleast_2d(wo)
        ok = (wi[:, 2] > 1e-9) & (wo[:, 2] > 1e-9)
        h = wi + wo
        h = h / np.maximum(np.linalg.norm(h, axis=1, keepdims=True), 1e-300)
        d = 1.0 / (np.pi * ax * ay * ((h[:, 0] / ax) ** 2 + (h[:, 1] / ay) ** 2 + h[:, 2] ** 2) ** 2)
        g2 = 1.0 / (1.0 + _lambda(wi, ax, ay) + _lambda(wo, ax, ay))
        cos = np.where(ok, 4.0 * wi[:, 2] * wo[:, 2], 1.0)
        spec = d * g2 / cos
        return np.where(ok[:, None], kd / np.pi + ks * spec[:, None], 0.0)
    return f


def angles_brdf(brdf: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> Callable[[np.ndarray], np.ndarray]:
    """The same BRDF of (N, 4) [theta_i, phi_i, theta_o, phi_o] angles in radians."""
    from brdfdb.geometry import angles_to_directions

    return lambda angles: brdf(*angles_to_directions(angles))
