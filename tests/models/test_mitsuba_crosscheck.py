"""Mitsuba 3 as an independent implementation of the Walter 2007 models (variant scalar_rgb).

Mitsuba's ``bsdf.eval(ctx, si, wo)`` returns f cos(theta_o) in the local frame, with ``si.wi``
the other direction; we divide by wo.z. Mitsuba computes in float32, so the comparison is at
1e-4 relative where the value is not tiny (above 1e-4 of the largest value of the set).
1,000 seeded direction pairs per configuration: half uniform on the hemisphere, half
reflected about half vectors drawn from a Beckmann lobe of the configuration's alpha, so that
even a sharp lobe is sampled where it is large.
"""

from __future__ import annotations

import numpy as np
import pytest

from brdfdb.models import get_model
from tests.mitsuba_eval import mitsuba_f

mi = pytest.importorskip("mitsuba")

N_PAIRS = 1000
RTOL = 1e-4
ETA = [0.2, 1.5, 3.0]
KAPPA = [3.0, 0.0, 8.0]


@pytest.fixture(scope="module", autouse=True)
def _variant() -> None:
    mi.set_variant("scalar_rgb")


def make_pairs(alpha: float, seed: int = 20261213) -> tuple[np.ndarray, np.ndarray]:
    gen = np.random.default_rng(seed)
    v = gen.normal(size=(2, N_PAIRS, 3))
    v[..., 2] = np.abs(v[..., 2])
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    wi, wo = v[0], v[1].copy()
    half = N_PAIRS // 2
    tan = alpha * np.sqrt(-np.log1p(-gen.random(half)))
    phi = 2 * np.pi * gen.random(half)
    h = np.stack([tan * np.cos(phi), tan * np.sin(phi), np.ones(half)], axis=1)
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    refl = 2 * np.einsum("ij,ij->i", wi[:half], h)[:, None] * h - wi[:half]
    keep = refl[:, 2] > 1e-3
    wo[:half][keep] = refl[keep]
    return wi, wo


@pytest.fixture(scope="module")
def pairs() -> tuple[np.ndarray, np.ndarray]:
    return make_pairs(0.3)


def _rgb(values: list[float]) -> dict:
    return {"type": "rgb", "value": values}




def _compare(ours: np.ndarray, theirs: np.ndarray, rtol: float = RTOL) -> float:
    ours = np.broadcast_to(ours, theirs.shape)
    big = theirs > 1e-4 * theirs.max()
    assert big.sum() > 100  # enough of the lobe is compared
    rel = np.abs(ours[big] / theirs[big] - 1)
    assert rel.max() <= rtol, rel.max()
    tiny = ~big
    assert np.all(np.abs(ours[tiny] - theirs[tiny]) <= 2e-4 * theirs.max())
    return float(rel.max())


@pytest.mark.parametrize("alpha", [0.02, 0.1, 0.4, 1.0])
@pytest.mark.parametrize("dist", ["beckmann", "ggx"])
def test_roughconductor(dist: str, alpha: float) -> None:
    wi, wo = make_pairs(alpha)
    bsdf = mi.load_dict({"type": "roughconductor", "distribution": dist, "alpha": alpha,
                         "eta": _rgb(ETA), "k": _rgb(KAPPA), "sample_visible": False})
    ours = get_model(f"walter2007:{dist}_conductor").eval(
        {"kd": 0.0, "ks": 1.0, "m": alpha, "eta": ETA, "kappa": KAPPA}, wi, wo)
    _compare(ours, mitsuba_f(bsdf, wi, wo))


OTHER_INDICES = [([1.0, 1.2, 2.5], [0.0, 0.5, 1.0]), ([5.0, 9.0, 10.0], [20.0, 10.0, 2.0])]


@pytest.mark.parametrize(("eta", "kappa"), OTHER_INDICES)
def test_roughconductor_other_indices(eta: list[float], kappa: list[float], pairs) -> None:
    wi, wo = pairs
    bsdf = mi.load_dict({"type": "roughconductor", "distribution": "ggx", "alpha": 0.3,
                         "eta": _rgb(eta), "k": _rgb(kappa)})
    p = {"kd": 0.0, "ks": 1.0, "m": 0.3, "eta": eta, "kappa": kappa}
    ours = get_model("walter2007:ggx_conductor").eval(p, wi, wo)
    _compare(ours, mitsuba_f(bsdf, wi, wo))


@pytest.mark.parametrize("int_ior", [1.33, 1.5, 2.4])
@pytest.mark.parametrize(("dist", "alpha"), [("beckmann", 0.1), ("ggx", 0.05), ("ggx", 0.5)])
def test_roughplastic_specular_layer(dist: str, alpha: float, int_ior: float) -> None:
    """roughplastic with diffuse_reflectance 0 is dielectric F(int_ior/ext_ior) D G / (4 cos cos)."""
    wi, wo = make_pairs(alpha)
    bsdf = mi.load_dict({"type": "roughplastic", "distribution": dist, "alpha": alpha,
                         "int_ior": int_ior, "ext_ior": 1.0, "diffuse_reflectance": _rgb([0.0, 0.0, 0.0])})
    ours = get_model(f"walter2007:{dist}_dielectric").eval({"kd": 0.0, "ks": 1.0, "m": alpha, "eta": int_ior},
                                                           wi, wo)
    _compare(ours, mitsuba_f(bsdf, wi, wo))


def test_relative_ior_uses_the_ratio(pairs) -> None:
    """int_ior 2.0 against ext_ior 1.333 behaves as eta = 1.5 (Mitsuba: eta = int/ext)."""
    wi, wo = pairs
    bsdf = mi.load_dict({"type": "roughplastic", "distribution": "ggx", "alpha": 0.2, "int_ior": 2.0,
                         "ext_ior": 1.333, "diffuse_reflectance": _rgb([0.0, 0.0, 0.0])})
    ours = get_model("walter2007:ggx_dielectric").eval({"kd": 0.0, "ks": 1.0, "m": 0.2, "eta": 2.0 / 1.333},
                                                       wi, wo)
    _compare(ours, mitsuba_f(bsdf, wi, wo))


def test_swapping_si_wi_and_wo_gives_the_same_f(pairs) -> None:
    """Mitsuba's f is reciprocal too: eval(si.wi = wo, wo = wi) / cos(theta_i) equals our f."""
    wi, wo = pairs
    bsdf = mi.load_dict({"type": "roughconductor", "distribution": "beckmann", "alpha": 0.2,
                         "eta": _rgb(ETA), "k": _rgb(KAPPA)})
    ours = get_model("walter2007:beckmann_conductor").eval(
        {"kd": 0.0, "ks": 1.0, "m": 0.2, "eta": ETA, "kappa": KAPPA}, wi, wo)
    _compare(ours, mitsuba_f(bsdf, wo, wi))


def test_mitsuba_beckmann_uses_the_rational_masking(pairs) -> None:
    """Against the exact erf Smith-Beckmann Mitsuba differs by up to about 0.6 % (measured here
    0.3-0.63 %), far above float32 noise: Mitsuba uses Walter's eq. (27)."""
    wi, wo = pairs
    bsdf = mi.load_dict({"type": "roughconductor", "distribution": "beckmann", "alpha": 0.5,
                         "eta": _rgb(ETA), "k": _rgb(KAPPA)})
    theirs = mitsuba_f(bsdf, wi, wo)
    p = {"kd": 0.0, "ks": 1.0, "m": 0.5, "eta": ETA, "kappa": KAPPA}
    big = theirs > 1e-4 * theirs.max()
    exact = get_model("walter2007:beckmann_exact_conductor").eval(p, wi, wo)
    rel = np.abs(exact[big] / theirs[big] - 1)
    assert 3e-3 < rel.max() < 6.5e-3
    _compare(get_model("walter2007:beckmann_conductor").eval(p, wi, wo), theirs)
