"""Anisotropic microfacet model (heitz2014): Mitsuba 3, symmetries, isotropic limit, energy.

References: Mitsuba 3 ``roughconductor`` with ``alpha_u`` / ``alpha_v`` (variant scalar_rgb) as an
independent implementation: its tangent is the local +x, so a model frame turned by r about +z is
Mitsuba evaluated on the directions turned by -r (``mitsuba_f``); float32 there, so 1e-4
relative where the value is not tiny. Energy by Monte Carlo with h drawn from D cos(theta_h):
slopes (h_u, h_v)/h_z drawn from the slope densities of Heitz 2014 (Beckmann: normal with
variance alpha^2/2 per axis; GGX: the isotropic GGX slope of roughness 1 stretched by alpha_u,
alpha_v), the pdf written here from those densities, not from the model. The 50-digit mpmath
reference at grazing and degenerate directions and every parameter bound is in
tests/stability (the sweep covers every registered model).
"""

from __future__ import annotations

import numpy as np
import pytest

from brdfdb.geometry import spherical_to_vector
from brdfdb.models import get_model
from brdfdb.models.heitz2014 import VARIANTS
from brdfdb.models.tangent import canonical_rotation
from tests.mitsuba_eval import mitsuba_f, rotate_about_z

KEYS = [cls().key for cls in VARIANTS]
ETA, KAPPA = [0.2, 1.5, 3.0], [3.0, 0.0, 8.0]


def _params(key: str, au: float = 0.08, av: float = 0.3, rot: float = 0.6) -> dict:
    p = {"kd": [0.05, 0.1, 0.2], "ks": [1.0, 0.8, 0.6], "alpha_u": au, "alpha_v": av, "rotation": rot}
    if key.endswith("conductor"):
        return p | {"eta": ETA, "kappa": KAPPA}
    return p | {"F0": [0.9, 0.04, 0.5]}


@pytest.mark.parametrize("key", KEYS)
def test_reciprocity(key: str, physics, rng) -> None:
    physics.assert_reciprocal(get_model(key), _params(key), rng)


@pytest.mark.parametrize("key", KEYS)
def test_shapes_agree(key: str, physics, rng) -> None:
    physics.assert_shapes_agree(get_model(key), _params(key), rng, channels=3)


@pytest.mark.parametrize("key", KEYS)
def test_isotropic_limit_is_walter2007(key: str, physics, rng) -> None:
    """alpha_u = alpha_v = m at any rotation: the isotropic Walter 2007 model of the same D, G, F."""
    wi, wo = physics.hemisphere(rng, 2000), physics.hemisphere(rng, 2000)
    p = _params(key, 0.2, 0.2, 1.1)
    iso = {k: v for k, v in p.items() if k not in ("alpha_u", "alpha_v", "rotation")} | {"m": 0.2}
    ours = get_model(key).eval(p, wi, wo)
    walter = get_model(key.replace("heitz2014", "walter2007")).eval(iso, wi, wo)
    np.testing.assert_allclose(ours, walter, rtol=1e-12, atol=1e-300)


@pytest.mark.parametrize("key", KEYS)
def test_rotation_symmetries(key: str, physics, rng) -> None:
    """r + pi is the same BRDF, and so is (alpha_v, alpha_u, r + pi/2); canonical_rotation maps
    both to the same triple."""
    model = get_model(key)
    wi, wo = physics.hemisphere(rng, 2000), physics.hemisphere(rng, 2000)
    base = model.eval(_params(key, 0.08, 0.3, 0.6), wi, wo)
    np.testing.assert_allclose(model.eval(_params(key, 0.08, 0.3, 0.6 + np.pi), wi, wo), base, rtol=1e-9)
    swapped = _params(key, 0.3, 0.08, 0.6 + np.pi / 2)
    np.testing.assert_allclose(model.eval(swapped, wi, wo), base, rtol=1e-9)
    assert canonical_rotation(0.3, 0.08, 0.6 + np.pi / 2) == pytest.approx((0.08, 0.3, 0.6))
    # and the rotation matters: turned by pi/4 the lobe is another one
    turned = model.eval(_params(key, 0.08, 0.3, 0.6 + np.pi / 4), wi, wo)
    assert np.max(np.abs(turned - base)) > 0.1 * base.max()


def test_highlight_stretches_along_the_rougher_axis() -> None:
    """Light at normal incidence, view 20 deg off the normal: with alpha_u < alpha_v and rotation 0
    the lobe is wider along y (v) than along x (u); rotated by pi/2 the other way round."""
    model = get_model("heitz2014:ggx_schlick")
    wi = np.array([0.0, 0.0, 1.0])
    along_x, along_y = spherical_to_vector(0.35, 0.0), spherical_to_vector(0.35, np.pi / 2)
    p = _params("x_schlick", 0.05, 0.4, 0.0)
    assert model.eval(p, wi, along_y)[0] > 10 * model.eval(p, wi, along_x)[0]
    p = _params("x_schlick", 0.05, 0.4, np.pi / 2)
    assert model.eval(p, wi, along_x)[0] > 10 * model.eval(p, wi, along_y)[0]


def _slopes(dist: str, au: float, av: float, n: int, rng: np.random.Generator) -> tuple:
    """Slopes (s_u, s_v) drawn from D cos(theta_h) and their density in slope space."""
    if dist == "beckmann":
        su, sv = rng.normal(0, au / np.sqrt(2), n), rng.normal(0, av / np.sqrt(2), n)
        dens = np.exp(-(su / au) ** 2 - (sv / av) ** 2) / (np.pi * au * av)
    else:
        u, phi = rng.random(n), 2 * np.pi * rng.random(n)
        r = np.sqrt(u / (1 - u))
        su, sv = au * r * np.cos(phi), av * r * np.sin(phi)
        dens = 1 / (np.pi * au * av * (1 + (su / au) ** 2 + (sv / av) ** 2) ** 2)
    return su, sv, dens


def _albedo(key: str, p: dict, wi: np.ndarray, rng: np.random.Generator, n: int = 200_000) -> tuple:
    """int f cos(theta_o) d omega_o with h from D cos(theta_h) (in the model's rotated frame)."""
    dist = "ggx" if "ggx" in key else "beckmann"
    su, sv, dens = _slopes(dist, p["alpha_u"], p["alpha_v"], n, rng)
    c, s = np.cos(p["rotation"]), np.sin(p["rotation"])
    hx, hy = c * su - s * sv, s * su + c * sv  # back from the model frame to the tangent frame
    h = np.stack([-hx, -hy, np.ones(n)], axis=1)
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    cos4 = h[:, 2] ** 4
    pdf_h = dens / cos4 * h[:, 2]  # D cos(theta_h), D = slope density / cos^4
    wi = np.broadcast_to(wi, h.shape)
    d = np.einsum("ij,ij->i", wi, h)
    wo = 2 * d[:, None] * h - wi
    pdf = pdf_h / (4 * np.abs(d))
    f = get_model(key).eval(p, wi, wo)[:, 0]
    w = np.where((wo[:, 2] > 0) & (d > 0), f * np.clip(wo[:, 2], 0, None) / pdf, 0.0)
    return float(w.mean()), float(w.std(ddof=1) / np.sqrt(n))


@pytest.mark.parametrize("dist", ["ggx", "beckmann"])
def test_energy_conservation(dist: str, physics, rng) -> None:
    """ks = 1, kd = 0, F = 1: albedo <= 1 at every incidence and roughness pair, close to 1 for a
    smooth surface at normal incidence; the importance estimate agrees with cosine sampling."""
    key = f"heitz2014:{dist}_schlick"
    for au, av in ((0.01, 0.05), (0.05, 0.5), (0.3, 1.0)):
        for theta in (0.0, 0.8, 1.3, 1.55):
            p = {"kd": 0.0, "ks": 1.0, "alpha_u": au, "alpha_v": av, "rotation": 0.4, "F0": 1.0}
            mean, err = _albedo(key, p, spherical_to_vector(theta, 1.0), rng)
            assert mean <= 1.0 + 4 * err + 1e-9, (au, av, theta, mean, err)
            if au == 0.01 and theta == 0.0:
                assert mean > 0.99
    p = {"kd": 0.0, "ks": 1.0, "alpha_u": 0.3, "alpha_v": 0.6, "rotation": 0.4, "F0": 1.0}
    wi = spherical_to_vector(0.7, 2.0)
    a, ea = _albedo(key, p, wi, rng)
    b, eb = physics.directional_albedo(get_model(key), p, wi, rng)
    assert abs(a - b[0]) <= 4 * np.hypot(ea, eb[0])


# --- Mitsuba 3 --------------------------------------------------------------------------------






def _lobe_pairs(au: float, av: float, rotation: float, n: int = 1000, seed: int = 20261216) -> tuple:
    """Half uniform pairs, half reflected about half vectors from the lobe itself (so a sharp
    lobe is compared where it is large)."""
    gen = np.random.default_rng(seed)
    v = gen.normal(size=(2, n, 3))
    v[..., 2] = np.abs(v[..., 2])
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    wi, wo = v[0], v[1].copy()
    half = n // 2
    su, sv = gen.normal(0, au, half), gen.normal(0, av, half)
    c, s = np.cos(rotation), np.sin(rotation)
    h = np.stack([c * su - s * sv, s * su + c * sv, np.ones(half)], axis=1)
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    refl = 2 * np.einsum("ij,ij->i", wi[:half], h)[:, None] * h - wi[:half]
    keep = refl[:, 2] > 1e-3
    wo[:half][keep] = refl[keep]
    return _float32_in_mitsuba_frame(wi, rotation), _float32_in_mitsuba_frame(wo, rotation)


def _float32_in_mitsuba_frame(w: np.ndarray, rotation: float) -> np.ndarray:
    """w moved so that its components in Mitsuba's (turned) frame are float32 numbers: Mitsuba then
    sees our exact directions, and a sharp lobe compares arithmetic, not float32 input rounding
    (which alone moves a Beckmann alpha 0.02 lobe by 1.1e-4 relative)."""
    return rotate_about_z(rotate_about_z(w, -rotation).astype(np.float32).astype(np.float64), rotation)


@pytest.mark.parametrize(("au", "av", "rotation"), [(0.05, 0.3, 0.0), (0.3, 0.05, 0.5), (0.02, 0.2, 2.0),
                                                    (0.5, 1.0, 1.3)])
@pytest.mark.parametrize("dist", ["beckmann", "ggx"])
def test_matches_mitsuba_roughconductor(dist: str, au: float, av: float, rotation: float) -> None:
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    bsdf = mi.load_dict({"type": "roughconductor", "distribution": dist, "alpha_u": au, "alpha_v": av,
                         "eta": {"type": "rgb", "value": ETA}, "k": {"type": "rgb", "value": KAPPA},
                         "sample_visible": False})
    wi, wo = _lobe_pairs(au, av, rotation)
    theirs = mitsuba_f(bsdf, wi, wo, rotation)
    ours = get_model(f"heitz2014:{dist}_conductor").eval(
        {"kd": 0.0, "ks": 1.0, "alpha_u": au, "alpha_v": av, "rotation": rotation, "eta": ETA,
         "kappa": KAPPA}, wi, wo)
    big = theirs > 1e-4 * theirs.max()
    assert big.sum() > 100
    rel = np.abs(ours[big] / theirs[big] - 1)
    assert rel.max() <= 1e-4, rel.max()
    assert np.all(np.abs(ours[~big] - theirs[~big]) <= 2e-4 * theirs.max())


@pytest.mark.parametrize("key", KEYS)
def test_a_goniometric_set_gives_what_each_pair_gives_alone(key: str) -> None:
    """G1 is computed once per distinct direction of a set that repeats them (few incidences,
    one outgoing grid): each pair evaluated on its own (nothing to share) is the reference."""
    model, params = get_model(key), _params(key)
    theta, phi = np.meshgrid(np.radians(np.arange(0.0, 90.0, 10.0)), np.radians(np.arange(-180.0, 180, 30.0)))
    grid = spherical_to_vector(theta.ravel(), phi.ravel())
    wi = np.repeat(grid[::11], len(grid), axis=0)
    wo = np.tile(grid, (len(grid[::11]), 1))
    geom = model.prepare(wi, wo)
    assert geom.sides["i"].inverse is not None and geom.sides["o"].inverse is not None
    together = model.eval_prepared(params, geom)
    alone = np.vstack([model.eval(params, a[None], b[None]) for a, b in zip(wi, wo, strict=True)])
    np.testing.assert_allclose(together, alone, rtol=1e-13, atol=0.0)
