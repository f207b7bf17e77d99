"""Cook & Torrance (1982) and Walter et al. (2007) written directly from the papers' equations.

A test-only, independent reference for the frozen tables of ``test_cook_torrance1982.py`` and
``test_walter2007.py`` (which come from the project's own mpmath code): plain float64 numpy in
the papers' own variables (angles by arccos, tan of the angle, the textbook Fresnel), sharing
no code and none of the rewritten identities of :mod:`brdfdb.models` (no unnormalised half
vector, no cancellation-free 1 - cos, no Dawson-integral normalisation).

References
----------
R. L. Cook, K. E. Torrance, "A Reflectance Model for Computer Graphics", ACM TOG 1(1), 1982,
pp. 7-24: R_s = F D G / (pi (N.L)(N.V)) (Sec. 4); D Beckmann = exp(-(tan a / m)^2) / (m^2 cos^4 a),
D Gaussian = c exp(-(a / m)^2) (Sec. 4.1); G = min(1, 2 (N.H)(N.V)/(V.H), 2 (N.H)(N.L)/(V.H))
(Sec. 4.1); F = 1/2 (g - c)^2/(g + c)^2 {1 + [c (g + c) - 1]^2 / [c (g - c) + 1]^2},
c = V.H, g^2 = n^2 + c^2 - 1 (Sec. 4.2, real n).
B. Walter, S. R. Marschner, H. Li, K. E. Torrance, EGSR 2007: eq. (20) f = F D G / (4 |i.n| |o.n|),
eq. (23) G = G1(i) G1(o); Beckmann D and G1 eq. (25); rational G1 eq. (27); GGX D eq. (33), G1 eq. (34).
M. Born, E. Wolf, *Principles of Optics*, 7th ed., Sec. 1.5.2 and 14.2: r_s, r_p for a complex n.
C. Schlick, CGF 13(3) 1994, eq. (15).

The Gaussian's c is left open by Cook & Torrance; brdfdb fixes it so that D integrates (times
cos a) to pi like their Beckmann D. Here that c comes from numerical quadrature.
"""

from __future__ import annotations

import itertools
from functools import cache

import numpy as np
from scipy import integrate, special


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def angles(wi: np.ndarray, wo: np.ndarray) -> dict[str, np.ndarray]:
    """N.L, N.V, N.H, V.H and the angle a between N and H, as Cook & Torrance name them."""
    h = _unit(wi + wo)
    n_h = h[:, 2]
    return {"NL": wi[:, 2], "NV": wo[:, 2], "NH": n_h, "VH": np.einsum("ij,ij->i", wo, h),
            "alpha": np.arccos(np.clip(n_h, -1.0, 1.0))}


def fresnel_cook_torrance(c: np.ndarray, n: float) -> np.ndarray:
    """Cook & Torrance 1982, Sec. 4.2: the unpolarised Fresnel reflectance of a real index n."""
    g = np.sqrt(n * n + c * c - 1.0)
    return 0.5 * (g - c) ** 2 / (g + c) ** 2 * (1.0 + (c * (g + c) - 1.0) ** 2 / (c * (g - c) + 1.0) ** 2)


def fresnel_born_wolf(c: np.ndarray, eta: float, kappa: float) -> np.ndarray:
    """(|r_s|^2 + |r_p|^2) / 2 for the complex index n = eta + i kappa (Born & Wolf 14.2)."""
    n = complex(eta, kappa)
    cos_t = np.sqrt(n * n - (1.0 - c * c) + 0j) / n  # n cos(theta_t), Snell's law with sin_t = sin_i / n
    r_s = (c - n * cos_t) / (c + n * cos_t)
    r_p = (n * c - cos_t) / (n * c + cos_t)
    return 0.5 * (np.abs(r_s) ** 2 + np.abs(r_p) ** 2)


def fresnel_schlick(c: np.ndarray, f0: float) -> np.ndarray:
    """Schlick 1994 eq. (15)."""
    return f0 + (1.0 - f0) * (1.0 - c) ** 5


def beckmann_cook_torrance(alpha: np.ndarray, m: float) -> np.ndarray:
    """Cook & Torrance's Beckmann D (no 1/pi: it integrates, times cos a, to pi)."""
    return np.exp(-(np.tan(alpha) / m) ** 2) / (m * m * np.cos(alpha) ** 4)


@cache
def gaussian_constant(m: float) -> float:
    """c making int c exp(-(a/m)^2) cos a d omega = pi over the hemisphere (as Beckmann's D)."""
    edges = sorted({0.0, *(k * m for k in (1, 3, 8) if k * m < np.pi / 2), np.pi / 2})
    total = sum(integrate.quad(lambda a: np.exp(-(a / m) ** 2) * np.cos(a) * np.sin(a), lo, hi,
                               epsabs=0, epsrel=1e-13, limit=200)[0]
                for lo, hi in itertools.pairwise(edges))
    return np.pi / (2.0 * np.pi * total)


def gaussian_cook_torrance(alpha: np.ndarray, m: float) -> np.ndarray:
    return gaussian_constant(m) * np.exp(-(alpha / m) ** 2)


def vgroove(a: dict[str, np.ndarray]) -> np.ndarray:
    """Cook & Torrance's G (Sec. 4.1)."""
    return np.minimum(1.0, np.minimum(2 * a["NH"] * a["NV"] / a["VH"], 2 * a["NH"] * a["NL"] / a["VH"]))


def cook_torrance(wi: np.ndarray, wo: np.ndarray, *, kd: float, ks: float, m: float, dist: str,
                  fresnel: tuple[str, float, float], published: bool) -> np.ndarray:
    """kd/pi + ks F D G / (pi (N.L)(N.V)) as published; the Walter form divides D by pi and the
    denominator pi by 4 (a quarter of it). Pairs must be above the horizon."""
    a = angles(wi, wo)
    d = (beckmann_cook_torrance if dist == "beckmann" else gaussian_cook_torrance)(a["alpha"], m)
    spec = _fresnel(fresnel, a["VH"]) * d * vgroove(a) / (np.pi * a["NL"] * a["NV"])
    return kd / np.pi + ks * (spec if published else spec / 4.0)


def _fresnel(fresnel: tuple[str, float, float], c: np.ndarray) -> np.ndarray:
    kind, x, y = fresnel
    if kind == "conductor":
        return fresnel_born_wolf(c, x, y)
    if kind == "dielectric":
        return fresnel_cook_torrance(c, x)
    return fresnel_schlick(c, x)


def _tan(w: np.ndarray) -> np.ndarray:
    return np.tan(np.arccos(np.clip(w[:, 2], -1.0, 1.0)))


def walter_d(alpha: np.ndarray, m: float, dist: str) -> np.ndarray:
    """Walter 2007 eq. (25) Beckmann and eq. (33) GGX, normalised."""
    t2, c4 = np.tan(alpha) ** 2, np.cos(alpha) ** 4
    if dist == "ggx":
        return m * m / (np.pi * c4 * (m * m + t2) ** 2)
    return np.exp(-t2 / (m * m)) / (np.pi * m * m * c4)


def walter_g1(w: np.ndarray, m: float, form: str) -> np.ndarray:
    """Walter 2007 Smith G1: exact Beckmann eq. (25), rational eq. (27), GGX eq. (34)."""
    t = _tan(w)
    if form == "ggx":
        return 2.0 / (1.0 + np.sqrt(1.0 + m * m * t * t))
    with np.errstate(divide="ignore", invalid="ignore"):  # t = 0 (the normal): a = inf, G1 = 1
        a = 1.0 / (m * t)
    if form == "beckmann":
        with np.errstate(invalid="ignore"):
            return np.where(t > 0, 2.0 / (1.0 + special.erf(a) + np.exp(-a * a) / (a * np.sqrt(np.pi))), 1.0)
    with np.errstate(invalid="ignore"):
        return np.where(a < 1.6, (3.535 * a + 2.181 * a * a) / (1.0 + 2.276 * a + 2.577 * a * a), 1.0)


def walter(wi: np.ndarray, wo: np.ndarray, *, kd: float, ks: float, m: float, dist: str, g1: str,
           fresnel: tuple[str, float, float]) -> np.ndarray:
    """kd/pi + ks F(i.h) D(h) G1(i) G1(o) / (4 |i.n| |o.n|) (Walter 2007 eq. 20, 23)."""
    a = angles(wi, wo)
    g = walter_g1(wi, m, g1) * walter_g1(wo, m, g1)
    spec = _fresnel(fresnel, a["VH"]) * walter_d(a["alpha"], m, dist) * g
    return kd / np.pi + ks * spec / (4.0 * a["NL"] * a["NV"])
