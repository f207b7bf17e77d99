"""Frames and Rusinkiewicz coordinates (checked against their defining identities)."""

from __future__ import annotations

import numpy as np

from brdfdb import geometry
from brdfdb.geometry import (
    above_horizon,
    angles_to_directions,
    directions_to_angles,
    distinct_rows,
    from_half_diff,
    normalize,
    spherical_to_vector,
    to_half_diff,
)


def random_pairs(rng, n=2000):
    wi = normalize(rng.normal(size=(n, 3)) * [1, 1, 0] + [0, 0, 1] * rng.uniform(0.05, 1, (n, 1)))
    wo = normalize(rng.normal(size=(n, 3)) * [1, 1, 0] + [0, 0, 1] * rng.uniform(0.05, 1, (n, 1)))
    return wi, wo


def test_half_diff_round_trip(rng):
    wi, wo = random_pairs(rng)
    th, ph, td, pd = to_half_diff(wi, wo)
    wi2, wo2 = from_half_diff(th, ph, td, pd)
    np.testing.assert_allclose(wi2, wi, atol=1e-12)
    np.testing.assert_allclose(wo2, wo, atol=1e-12)


def test_half_diff_definitions(rng):
    """theta_h is the angle of the half vector; theta_d the angle between wi and it (Rusinkiewicz 1998)."""
    wi, wo = random_pairs(rng)
    th, _, td, _ = to_half_diff(wi, wo)
    h = normalize(wi + wo)
    np.testing.assert_allclose(np.cos(th), h[:, 2], atol=1e-12)
    np.testing.assert_allclose(np.cos(td), np.sum(wi * h, axis=1), atol=1e-12)


def test_zero_half_vector_stays_finite():
    wi = np.array([[0.6, 0.0, 0.8]])
    values = to_half_diff(wi, -wi)
    assert all(np.isfinite(v).all() for v in values)


def test_angles_round_trip(rng):
    wi, wo = random_pairs(rng)
    wi2, wo2 = angles_to_directions(directions_to_angles(wi, wo))
    np.testing.assert_allclose(wi2, wi, atol=1e-12)
    np.testing.assert_allclose(wo2, wo, atol=1e-12)


def test_horizon_mask():
    up, flat, down = [0, 0, 1.0], [1.0, 0, 0], [0, 0.6, -0.8]
    mask = above_horizon(np.array([up, up, flat, down]), np.array([up, flat, up, up]))
    assert mask.tolist() == [True, False, False, False]


def test_mirror_cosine_keeps_its_digits_where_the_terms_cancel(rng):
    """R.V against 50-digit mpmath on the exact float inputs, near R.V = 0 (light 30 deg, view 60 deg)."""
    import mpmath

    from brdfdb.geometry import mirror_cosine, spherical_to_vector

    theta_o = np.radians(60.0) + rng.uniform(-1e-9, 1e-9, 200)
    wi = np.tile(spherical_to_vector(np.radians(30.0), 0.0), (200, 1))  # R at 30 deg on the far side
    wo = spherical_to_vector(theta_o, np.zeros(200))
    got = mirror_cosine(wi, wo)
    mpmath.mp.dps = 50
    for k in range(200):
        x, y = (list(map(mpmath.mpf, map(float, v))) for v in (wi[k], wo[k]))
        ref = -x[0] * y[0] - x[1] * y[1] + x[2] * y[2]
        assert abs(got[k] - ref) <= 2 * abs(ref) * 2.0**-52


def test_reflect_and_mirror_agree_and_keep_the_angle() -> None:
    """reflect(w, +z) is mirror(w); reflecting about a unit n keeps the angle to n and is an involution."""
    from brdfdb.geometry import mirror, normalize, reflect

    rng = np.random.default_rng(5)
    w = normalize(rng.normal(size=(200, 3)))
    n = normalize(rng.normal(size=(200, 3)))
    np.testing.assert_allclose(reflect(w, np.array([0.0, 0.0, 1.0])), mirror(w), atol=1e-15)
    r = reflect(w, n)
    np.testing.assert_allclose(np.sum(r * n, axis=1), np.sum(w * n, axis=1), atol=1e-14)
    np.testing.assert_allclose(reflect(r, n), w, atol=1e-14)


def test_isotropic_embedding_is_symmetric_and_ignores_phi_d_where_it_has_no_meaning() -> None:
    """Reciprocity (swapping wi and wo) and bilateral symmetry (phi -> -phi) leave the embedding
    unchanged; at theta_h = 0 the third coordinate is 0 whatever phi_d (Rusinkiewicz 1998)."""
    from brdfdb.geometry import from_half_diff, isotropic_embedding

    th, td, pd = np.array([0.3, 0.0, 1.1]), np.array([0.4, 0.7, 0.2]), np.array([0.5, 2.0, 3.0])
    wi, wo = from_half_diff(th, 0.0, td, pd)
    e = isotropic_embedding(wi, wo)
    np.testing.assert_allclose(isotropic_embedding(wo, wi), e, atol=1e-12)
    flip = np.array([1.0, -1.0, 1.0])
    np.testing.assert_allclose(isotropic_embedding(wi * flip, wo * flip), e, atol=1e-12)
    assert abs(e[1, 2]) < 1e-15 and np.allclose(e[:, :2], np.column_stack([th, td]), atol=1e-12)


def test_scaled_dot_keeps_its_digits_where_the_terms_cancel() -> None:
    """sum c_k u_k v_k against 50-digit mpmath on pairs built to cancel (Phong's coefficients
    -C_xy = C_z and v almost perpendicular to the mirror of u): relative error within a few ulp,
    where the naive sum loses most of its digits."""
    import mpmath

    from brdfdb.geometry import scaled_dot

    gen = np.random.default_rng(4)
    u = gen.normal(size=(200, 3))
    r = u * np.array([-1.0, -1.0, 1.0])
    v = np.cross(r, gen.normal(size=(200, 3))) + 1e-9 * r  # r.v = 1e-9 |r|^2
    k = float(np.sin(0.75 * np.pi))
    c = (-k, -k, k)
    got = scaled_dot(u, v, c)
    with mpmath.workdps(50):
        ref = [sum(mpmath.mpf(c[k]) * mpmath.mpf(u[i, k]) * mpmath.mpf(v[i, k]) for k in range(3))
               for i in range(len(u))]
        rel = [float(abs(mpmath.mpf(g) - r) / abs(r)) for g, r in zip(got, ref, strict=True)]
    assert max(rel) < 1e-15
    naive = (u * v) @ np.array(c)
    assert np.max(np.abs(naive - np.array(ref, dtype=float)) / np.abs(np.array(ref, dtype=float))) > 1e-12


def _grid_directions() -> np.ndarray:
    theta, phi = np.meshgrid(np.radians(np.arange(0, 90, 15.0)), np.radians(np.arange(-180, 180, 30.0)))
    return spherical_to_vector(theta.ravel(), phi.ravel())


def test_distinct_rows_maps_a_goniometric_set_back_exactly() -> None:
    """72 grid directions, each used 50 times in shuffled order: the map must give every row back
    bit for bit (the reference is the set itself)."""
    grid = _grid_directions()
    idx = np.random.default_rng(5).permutation(np.repeat(np.arange(len(grid)), 50))
    w = grid[idx]
    values, inverse = distinct_rows(w)
    assert len(values) == len({r.tobytes() for r in w})  # bitwise: -0.0 and 0.0 are two rows
    assert np.array_equal(values[inverse], w)


def test_distinct_rows_keeps_rows_whose_signs_differ_apart() -> None:
    """(x, y, z) and (-x, -y, z) differ only in two sign bits: a hash that adds the coordinates'
    bit patterns times constants would give both the same key."""
    grid = _grid_directions()
    turned = grid * np.array([-1.0, -1.0, 1.0])
    w = np.vstack([grid, turned, grid, turned])
    values, inverse = distinct_rows(w)
    assert np.array_equal(values[inverse], w)


def test_distinct_rows_declines_sets_that_hardly_repeat(rng) -> None:
    w = rng.normal(size=(30_000, 3))
    assert distinct_rows(w) is None  # a MERL-like set: the probe rules it out
    assert distinct_rows(np.vstack([w[:100]] * 3)) is not None


def test_distinct_rows_refuses_a_colliding_hash(monkeypatch) -> None:
    """Rows sharing a key but differing are caught by the exact check (forced here by a hash
    that maps everything to one key): None, never a wrong map."""
    monkeypatch.setattr(geometry, "_mix64", lambda h: np.zeros_like(h))
    w = np.vstack([_grid_directions()] * 3)
    assert distinct_rows(w) is None
