"""The Fresnel-curve match and the target-parameter search (brdfdb.export.refine)."""

from __future__ import annotations

import numpy as np
import pytest

from brdfdb.export import Lobe
from brdfdb.export.convert import schlick_as_conductor
from brdfdb.export.refine import ETA_GRID, K_GRID, conductor_like


def _pairs(rng: np.random.Generator, n: int = 3000) -> tuple[np.ndarray, np.ndarray]:
    out = []
    for _ in range(2):
        ct, ph = rng.uniform(0.05, 1.0, n), rng.uniform(0, 2 * np.pi, n)
        st = np.sqrt(1 - ct**2)
        out.append(np.column_stack([st * np.cos(ph), st * np.sin(ph), ct]))
    return out[0], out[1]


def test_a_conductor_on_the_grid_is_recovered(rng: np.random.Generator) -> None:
    """Analytic: when the source already is a conductor of grid values, the match is that conductor."""
    eta, k = float(ETA_GRID[25]), float(K_GRID[12])
    src = Lobe(kd=(0.0,) * 3, ks=(0.7,) * 3, alpha=0.2, distribution="beckmann", fresnel="conductor",
               eta=(eta,) * 3, k=(k,) * 3)
    wi, wo = _pairs(rng)
    got = conductor_like(src, wi, wo, np.ones(len(wi)), wi[:, 2])
    assert got.eta == pytest.approx((eta,) * 3) and got.k == pytest.approx((k,) * 3)
    assert got.ks == pytest.approx((0.7,) * 3, rel=1e-9)


def test_grazing_schlick_keeps_its_lobe(rng: np.random.Generator) -> None:
    """Schlick F0 = 0: the same-F0 conductor (eta 1, k 0) reflects nothing; the match keeps most of
    the lobe (cos-weighted L2 between lobes over the samples)."""
    src = Lobe(kd=(0.0,) * 3, ks=(0.25,) * 3, alpha=0.1, distribution="beckmann", fresnel="schlick",
               f0=(0.0,) * 3)
    wi, wo = _pairs(rng)
    ref = src.eval(wi, wo) * wi[:, 2:3]

    def dist(lobe: Lobe) -> float:
        return float(np.sqrt(np.mean((lobe.eval(wi, wo) * wi[:, 2:3] - ref) ** 2)))

    same_f0, _ = schlick_as_conductor(src)
    matched = conductor_like(src, wi, wo, np.ones(len(wi)), wi[:, 2])
    assert dist(same_f0) == pytest.approx(float(np.sqrt(np.mean(ref**2))), rel=1e-6)  # nothing reflected
    assert dist(matched) < 0.5 * dist(same_f0)
