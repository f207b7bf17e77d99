"""Directions in the local shading frame (DESIGN.md, Geometry and units).

The surface normal is +z; ``wi`` points from the surface toward the light and ``wo`` toward
the viewer, both unit vectors. Angles are radians. Half/difference coordinates follow
Rusinkiewicz, "A New Change of Variables for Efficient BRDF Representation", EGWR 1998, Sec. 3.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from brdfdb.safemath import COS_EPSILON, FloatArray, safe_acos, safe_sqrt

#: Relative cancellation (sum |terms| / |dot|) beyond which R.V is recomputed in double-double:
#: 16 means more than 4 bits lost to cancellation in the naive dot product.
_CANCELLATION_LIMIT = 16.0
_SPLITTER = 134217729.0  # 2^27 + 1, Dekker/Veltkamp splitting of a float64


def spherical_to_vector(theta: ArrayLike, phi: ArrayLike) -> FloatArray:
    """Unit vectors (..., 3) from polar angle theta (from +z) and azimuth phi."""
    theta = np.asarray(theta, dtype=np.float64)
    phi = np.asarray(phi, dtype=np.float64)
    sin_theta = np.sin(theta)
    return np.stack([sin_theta * np.cos(phi), sin_theta * np.sin(phi), np.cos(theta)], axis=-1)


def vector_to_spherical(w: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """(theta, phi) of vectors (..., 3); phi in (-pi, pi]. Vectors need not be normalised."""
    w = np.asarray(w, dtype=np.float64)
    norm = np.linalg.norm(w, axis=-1)
    cos_theta = np.divide(w[..., 2], norm, out=np.ones_like(norm), where=norm > 0)
    return safe_acos(cos_theta), np.arctan2(w[..., 1], w[..., 0])


def angles_to_directions(angles: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """(wi, wo) from an (..., 4) array of [theta_i, phi_i, theta_o, phi_o] in radians."""
    a = np.asarray(angles, dtype=np.float64)
    return spherical_to_vector(a[..., 0], a[..., 1]), spherical_to_vector(a[..., 2], a[..., 3])


def directions_to_angles(wi: ArrayLike, wo: ArrayLike) -> FloatArray:
    """Inverse of :func:`angles_to_directions`."""
    ti, pi_ = vector_to_spherical(wi)
    to, po = vector_to_spherical(wo)
    return np.stack([ti, pi_, to, po], axis=-1)


def normalize(v: ArrayLike) -> FloatArray:
    """v / |v|, with the zero vector mapped to zero (not NaN)."""
    v = np.asarray(v, dtype=np.float64)
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, norm, out=np.zeros_like(v), where=norm > 0)


def above_horizon(wi: ArrayLike, wo: ArrayLike) -> np.ndarray:
    """The shared horizon mask: True where both directions are strictly above the surface.

    Every model evaluates to 0 where this is False (DESIGN.md).
    """
    return (np.asarray(wi)[..., 2] > COS_EPSILON) & (np.asarray(wo)[..., 2] > COS_EPSILON)


def _mix64(h: np.ndarray) -> np.ndarray:
    """SplitMix64's finaliser (Steele, Lea & Flood, OOPSLA 2014): a bijection of uint64 in which
    every input bit reaches every output bit (a sign flip must not cancel between coordinates)."""
    h = h ^ (h >> np.uint64(30))
    h *= np.uint64(0xBF58476D1CE4E5B9)
    h ^= h >> np.uint64(27)
    h *= np.uint64(0x94D049BB133111EB)
    return h ^ (h >> np.uint64(31))


#: Rows of the probe that rules out a set of mostly distinct directions before the full sort.
_PROBE_ROWS = 4096


def _mostly_distinct(w: FloatArray) -> bool:
    """True when an evenly spread probe of the rows is almost all distinct (a MERL-like set)."""
    if w.shape[0] <= 4 * _PROBE_ROWS:
        return False
    probe = w[:: w.shape[0] // _PROBE_ROWS]
    return np.unique(probe, axis=0).shape[0] > 0.95 * probe.shape[0]


def distinct_rows(w: FloatArray) -> tuple[FloatArray, np.ndarray] | None:
    """(distinct rows (U, 3), inverse (N,)) of directions w (N, 3), or None when fewer than half
    of the rows repeat (a gather would then cost more than it saves).

    Goniometric sets hold few incidences (and often one outgoing grid), so a per-direction
    quantity (Smith's G1) need only be computed once per distinct direction. The rows are sorted
    by a 64-bit hash of their bit patterns (one integer sort, not a row-wise sort) and the
    result is checked exactly: rows sharing a key but differing give None, never a wrong map.
    """
    w = np.ascontiguousarray(w, dtype=np.float64)
    n = w.shape[0]
    if n < 2 or _mostly_distinct(w):
        return None
    bits = w.view(np.uint64)
    key = _mix64(bits[:, 0])
    for k in (1, 2):
        key = _mix64(key ^ bits[:, k])
    uniq, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    if 2 * uniq.size > n:
        return None
    values = w[first]
    inverse = inverse.reshape(-1).astype(np.intp)
    if not np.array_equal(values[inverse], w):
        return None
    return values, inverse


#: The sign flips of a mirror reflection about +z.
_MIRROR = np.array([-1.0, -1.0, 1.0])


def mirror(w: ArrayLike) -> FloatArray:
    """Mirror reflection of w about the normal +z: (-x, -y, z)."""
    w = np.asarray(w, dtype=np.float64)
    return w * _MIRROR


def reflect(w: ArrayLike, n: ArrayLike) -> FloatArray:
    """w mirrored about the unit vector n, 2 (w.n) n - w (the specular direction of w about a
    microfacet normal n; :func:`mirror` is the case n = +z, formed exactly)."""
    w = np.asarray(w, dtype=np.float64)
    n = np.asarray(n, dtype=np.float64)
    return 2.0 * np.sum(w * n, axis=-1, keepdims=True) * n - w


def _rot_z(v: FloatArray, angle: FloatArray) -> FloatArray:
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1], v[..., 2]], axis=-1)


def _rot_y(v: FloatArray, angle: FloatArray) -> FloatArray:
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * v[..., 0] + s * v[..., 2], v[..., 1], -s * v[..., 0] + c * v[..., 2]], axis=-1)


def to_half_diff(wi: ArrayLike, wo: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Rusinkiewicz (1998) coordinates (theta_h, phi_h, theta_d, phi_d) of direction pairs.

    A zero half vector (wi = -wo) is mapped to the normal so the result stays finite.
    """
    wi = np.asarray(wi, dtype=np.float64)
    wo = np.asarray(wo, dtype=np.float64)
    h = normalize(wi + wo)
    degenerate = ~np.any(h != 0.0, axis=-1)
    h = np.where(degenerate[..., None], np.array([0.0, 0.0, 1.0]), h)
    theta_h, phi_h = vector_to_spherical(h)
    d = _rot_y(_rot_z(wi, -phi_h), -theta_h)
    theta_d, phi_d = vector_to_spherical(d)
    return theta_h, phi_h, theta_d, phi_d


def isotropic_embedding(wi: ArrayLike, wo: ArrayLike) -> FloatArray:
    """(theta_h, theta_d, sin theta_h sin theta_d cos 2 phi_d) of direction pairs, (N, 3): the
    half/difference embedding in which Euclidean distance suits isotropic BRDFs.

    Reciprocity (phi_d ~ phi_d + pi) and bilateral symmetry (phi_d ~ -phi_d) make an isotropic
    BRDF a function of cos 2 phi_d; and phi_d stops mattering both at theta_d = 0 (wi = wo) and at
    theta_h = 0 (h on the normal: turning the pair about the normal changes nothing). The third
    coordinate vanishes at both, so samples at another phi_d count as near there. Embedding
    phi_d with theta_d alone kept it apart at theta_h = 0, which drew the highlight of sparse
    scattered data as a star with a gap through it.
    """
    theta_h, _, theta_d, phi_d = to_half_diff(wi, wo)
    return np.column_stack([theta_h, theta_d, np.sin(theta_h) * np.sin(theta_d) * np.cos(2 * phi_d)])


def from_half_diff(
    theta_h: ArrayLike, phi_h: ArrayLike, theta_d: ArrayLike, phi_d: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Inverse of :func:`to_half_diff`: (wi, wo) from half/difference angles."""
    theta_h = np.asarray(theta_h, dtype=np.float64)
    phi_h = np.asarray(phi_h, dtype=np.float64)
    d = spherical_to_vector(theta_d, phi_d)
    h = spherical_to_vector(theta_h, phi_h)
    wi = _rot_z(_rot_y(d, theta_h), phi_h)
    return wi, normalize(reflect(wi, h))


def cos_theta(w: ArrayLike) -> FloatArray:
    """cos(theta) of unit vectors (their z component)."""
    return np.asarray(w, dtype=np.float64)[..., 2]


def sin_theta(w: ArrayLike) -> FloatArray:
    """sin(theta) of unit vectors, never NaN (pbrt-v4 clamps Sin2Theta at 0)."""
    w = np.asarray(w, dtype=np.float64)
    return safe_sqrt(1.0 - w[..., 2] ** 2)


def _two_product(a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """a*b = p + e exactly (Dekker 1971), without FMA."""
    p = a * b
    ca, cb = _SPLITTER * a, _SPLITTER * b
    ah, bh = ca - (ca - a), cb - (cb - b)
    al, bl = a - ah, b - bh
    return p, ((ah * bh - p) + ah * bl + al * bh) + al * bl


def _compensated_dot(x: FloatArray, y: FloatArray) -> FloatArray:
    """Row-wise dot of (K, 3) arrays as if in twice the precision (Ogita, Rump & Oishi 2005, Dot2)."""
    p, s = _two_product(x[:, 0], y[:, 0])
    for k in (1, 2):
        h, r = _two_product(x[:, k], y[:, k])
        t = p + h
        z = t - p
        s = s + ((p - (t - z)) + (h - z)) + r
        p = t
    return p + s


def mirror_cosine(wi: ArrayLike, wo: ArrayLike) -> FloatArray:
    """R.V for R the mirror of wi, accurate to about 1 ulp even where the terms cancel.

    Near R.V = 0 (e.g. theta_i = 30 deg, theta_o = 60 deg in one plane) the naive dot loses all
    its digits, which (R.V)^n with small n and kd = 0 exposes directly.
    """
    wi = np.asarray(wi, dtype=np.float64)
    wo = np.asarray(wo, dtype=np.float64)
    terms = wi * wo
    terms *= _MIRROR  # exact: the terms of mirror(wi) * wo
    # Sums of the three columns rather than terms.sum(axis=1): the same additions in the same
    # order, about three times faster on a million pairs (a reduction over a short axis is slow).
    dot = (terms[:, 0] + terms[:, 1]) + terms[:, 2]
    np.abs(terms, out=terms)
    bad = (terms[:, 0] + terms[:, 1]) + terms[:, 2] > _CANCELLATION_LIMIT * np.abs(dot)
    if np.any(bad):
        dot[bad] = _compensated_dot(mirror(wi[bad]), wo[bad])
    return dot


def _two_sum(a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """a + b = s + e exactly (Knuth's TwoSum)."""
    s = a + b
    z = s - a
    return s, (a - (s - z)) + (b - z)


def scaled_dot(wi: ArrayLike, wo: ArrayLike, coeffs: tuple[float, float, float]) -> FloatArray:
    """sum_k c_k wi_k wo_k of (N, 3) arrays, as if in twice the precision (Ogita, Rump & Oishi 2005,
    Dot2, with each three-factor product split exactly): about 1 ulp even where the terms cancel.

    Lafortune's generalised cosine C_xy (x_i x_o + y_i y_o) + C_z z_i z_o cancels the way R.V
    does (C_xy = -C_z is Phong's lobe); a power n of it exposes that directly.
    """
    wi = np.asarray(wi, dtype=np.float64)
    wo = np.asarray(wo, dtype=np.float64)
    total = err = np.zeros(wi.shape[0])
    for k, c in enumerate(coeffs):
        p, e = _two_product(wi[:, k], wo[:, k])
        q, f = _two_product(np.full_like(p, c), p)
        total, s = _two_sum(total, q)
        err = err + s + f + c * e
    return total + err
