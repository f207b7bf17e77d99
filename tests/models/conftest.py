"""Shared fixtures and physics-test helpers for model tests.

Use them through fixtures, which every test module under tests/models/ sees without an import:

* ``rng`` — a seeded ``numpy.random.Generator`` (Mitsuba's ``np_rng``): reproducible draws;
* ``physics`` — a namespace of the helpers below: ``physics.assert_reciprocal(model, params, rng)``,
  ``physics.directional_albedo(model, params, wi, rng)``, ``physics.assert_shapes_agree(...)``,
  ``physics.hemisphere(rng, n)``, ``physics.check_frozen(...)``.

Frozen reference values are regenerated only on request: ``BRDFDB_REGEN_REFERENCE=1 pytest -s``
prints the fresh table (for pasting into the test) and skips the comparison.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from types import SimpleNamespace

import numpy as np
import pytest

from brdfdb.models.base import Model

SEED = 20261213
REGEN_ENV = "BRDFDB_REGEN_REFERENCE"


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(SEED)


def hemisphere(rng: np.random.Generator, n: int) -> np.ndarray:
    """n directions uniform on the upper hemisphere (z > 0), (n, 3)."""
    v = rng.normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    v[:, 2] = np.abs(v[:, 2])
    return v


def cosine_hemisphere(rng: np.random.Generator, n: int) -> np.ndarray:
    """n directions with density cos(theta)/pi on the upper hemisphere (Malley's method)."""
    r, phi = np.sqrt(rng.random(n)), 2 * np.pi * rng.random(n)
    return np.stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(np.maximum(1 - r * r, 0))], axis=1)


def assert_reciprocal(model: Model, params: Mapping[str, object], rng: np.random.Generator,
                      n: int = 4000, rtol: float = 1e-12) -> None:
    """f(wi, wo) = f(wo, wi) on random pairs (Helmholtz reciprocity)."""
    wi, wo = hemisphere(rng, n), hemisphere(rng, n)
    np.testing.assert_allclose(model.eval(params, wi, wo), model.eval(params, wo, wi), rtol=rtol, atol=0)


def directional_albedo(model: Model, params: Mapping[str, object], wi: Sequence[float],
                       rng: np.random.Generator, n: int = 200_000) -> tuple[np.ndarray, np.ndarray]:
    """Monte Carlo integral of f(wi, wo) cos(theta_o) over the hemisphere: (mean, std. error) per
    channel. Cosine-weighted sampling, so each sample is pi f."""
    wo = cosine_hemisphere(rng, n)
    samples = np.pi * model.eval(params, np.broadcast_to(np.asarray(wi, np.float64), wo.shape), wo)
    return samples.mean(axis=0), samples.std(axis=0, ddof=1) / np.sqrt(n)


def assert_shapes_agree(model: Model, params: Mapping[str, object], rng: np.random.Generator,
                        channels: int) -> None:
    """Shapes (3,), (N, 3) and (M, N, 3) give the same values, with a trailing channel axis."""
    wi, wo = hemisphere(rng, 12).reshape(3, 4, 3), hemisphere(rng, 12).reshape(3, 4, 3)
    batch = model.eval(params, wi, wo)
    assert batch.shape == (3, 4, channels)
    flat = model.eval(params, wi.reshape(-1, 3), wo.reshape(-1, 3))
    assert flat.shape == (12, channels)
    np.testing.assert_array_equal(flat.reshape(3, 4, channels), batch)
    single = model.eval(params, wi[1, 2], wo[1, 2])
    assert single.shape == (channels,)
    np.testing.assert_array_equal(single, batch[1, 2])


def check_frozen(computed: np.ndarray, frozen: Sequence[Sequence[float]],
                 regenerate: Callable[[], list[list[str]]], rtol: float = 1e-12) -> None:
    """Compare to frozen values; with $BRDFDB_REGEN_REFERENCE set, print fresh ones and skip."""
    if os.environ.get(REGEN_ENV):
        rows = regenerate()
        print("\n".join("    (" + ", ".join(r) + ")," for r in rows))
        pytest.skip("reference values regenerated (printed above); paste them into the test")
    np.testing.assert_allclose(computed, np.array(frozen, dtype=np.float64), rtol=rtol, atol=0)


#: 20 (theta_i, theta_o, phi_o - phi_i) in degrees: normal, in-plane both sides, off-plane,
#: near-mirror, grazing (89 deg), near-retro and one below-horizon case (value 0).
ANGLE_SWEEP_DEG: tuple[tuple[float, float, float], ...] = (
    (0, 0, 0), (0, 10, 0), (0, 45, 90), (10, 10, 180), (10, 12, 175), (20, 20, 180), (30, 30, 180),
    (30, 35, 170), (30, 60, 0), (30, 60, 180), (45, 45, 180), (45, 50, 190), (45, 20, 90),
    (60, 60, 180), (60, 61, 182), (70, 10, 45), (75, 75, 180), (89, 89, 180), (89, 1, 0), (95, 30, 180),
)


def sweep_directions() -> tuple[np.ndarray, np.ndarray]:
    """(wi, wo), each (20, 3), for :data:`ANGLE_SWEEP_DEG` with phi_i = 0."""
    from brdfdb.geometry import spherical_to_vector

    a = np.radians(np.array(ANGLE_SWEEP_DEG, dtype=np.float64))
    return spherical_to_vector(a[:, 0], 0.0), spherical_to_vector(a[:, 1], a[:, 2])


@pytest.fixture
def physics() -> SimpleNamespace:
    return SimpleNamespace(
        hemisphere=hemisphere, cosine_hemisphere=cosine_hemisphere, assert_reciprocal=assert_reciprocal,
        directional_albedo=directional_albedo, assert_shapes_agree=assert_shapes_agree,
        check_frozen=check_frozen, sweep_directions=sweep_directions, angle_sweep_deg=ANGLE_SWEEP_DEG,
    )
