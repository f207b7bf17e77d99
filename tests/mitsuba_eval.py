"""Evaluating a Mitsuba 3 BSDF on direction pairs, for the tests that check against Mitsuba."""

from __future__ import annotations

import numpy as np


def rotate_about_z(w: np.ndarray, angle: float) -> np.ndarray:
    """Directions (N, 3) turned by ``angle`` (radians) about the normal +z."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * w[:, 0] - s * w[:, 1], s * w[:, 0] + c * w[:, 1], w[:, 2]], axis=1)


def mitsuba_f(bsdf: object, wi: np.ndarray, wo: np.ndarray, rotation: float = 0.0) -> np.ndarray:
    """f (N, 3) in sr^-1 of a Mitsuba BSDF: its ``eval`` (which includes cos theta_o) divided by
    cos theta_o, with ``si.wi = wi`` in a frame whose normal is +z. ``rotation`` turns the BSDF's
    tangent frame about +z: Mitsuba's tangent is its local +x, so it is evaluated on the
    directions turned by -rotation. The caller has set a variant (``scalar_rgb``)."""
    import mitsuba as mi

    if rotation:
        wi, wo = rotate_about_z(wi, -rotation), rotate_about_z(wo, -rotation)
    ctx = mi.BSDFContext()
    out = np.empty((len(wi), 3))
    for k in range(len(wi)):
        si = mi.SurfaceInteraction3f()
        si.wi = mi.Vector3f(*wi[k])
        si.n = mi.Normal3f(0.0, 0.0, 1.0)
        si.sh_frame = mi.Frame3f(si.n)
        value = bsdf.eval(ctx, si, mi.Vector3f(*wo[k]))
        out[k] = [value[0], value[1], value[2]]
    return out / wo[:, 2:3]
