"""The tangent frame of anisotropic models: its rotation, the two roughnesses, rotated components.

Convention (DESIGN.md, Geometry and units): phi is measured from the tangent +x (the brushing or
principal direction). A model's ``rotation`` turns its own tangent frame about +z by that angle,
counter-clockwise seen from above: the model's u axis is (cos r, sin r, 0) and its v axis
(-sin r, cos r, 0). A direction's components in that frame are

    x_u =  cos r x + sin r y,    y_v = -sin r x + cos r y,

computed directly (not by expanding squares), so no cancellation enters x_u^2 or y_v^2 beyond one
rounding of each product. The rotation is fitted because a sample's mounting angle is never
known exactly.

Symmetry: every anisotropic model here depends on the components only through their squares, so
a rotation by pi changes nothing, and a rotation by pi/2 with alpha_u and alpha_v swapped
changes nothing either: (alpha_u, alpha_v, r) and (alpha_v, alpha_u, r + pi/2) are the same
BRDF. The search range [0, pi] therefore holds every BRDF twice; :func:`canonical_rotation` maps a
triple to the one with r in [0, pi/2).
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from brdfdb.models.base import Geometry, Param
from brdfdb.models.distributions import ALPHA_MIN
from brdfdb.models.microfacet import MicrofacetGeometry
from brdfdb.safemath import FloatArray

ROTATION = Param(
    name="rotation", unit="rad", lower=0.0, upper=float(np.pi), default=0.0, per_channel=False,
    log_scale=False, linear=False,
    guide="angle of the model's u axis from the tangent +x, about +z; 0 when the sample is mounted "
          "along its brushing direction (pi and 0 are the same)",
)
ALPHA_U = Param(
    name="alpha_u", unit="1", lower=ALPHA_MIN, upper=1.0, default=0.1, per_channel=False, log_scale=True,
    linear=False, guide="roughness along the u axis (RMS slope): 0.01-0.1 brushed metal along the "
                        "grooves, 0.1-0.5 across them",
)
ALPHA_V = Param(
    name="alpha_v", unit="1", lower=ALPHA_MIN, upper=1.0, default=0.1, per_channel=False, log_scale=True,
    linear=False, guide="roughness along the v axis (RMS slope); alpha_v = alpha_u is isotropic",
)


def rotated_xy(w: FloatArray, rotation: float) -> tuple[FloatArray, FloatArray]:
    """Components (x_u, y_v) of vectors w (N, 3) in the frame turned by ``rotation`` about +z."""
    c, s = np.cos(rotation), np.sin(rotation)
    x, y = w[:, 0], w[:, 1]
    return c * x + s * y, c * y - s * x


def canonical_rotation(alpha_u: float, alpha_v: float, rotation: float) -> tuple[float, float, float]:
    """The same BRDF written with its rotation in [0, pi/2) (see the module notes)."""
    r = float(np.mod(rotation, np.pi))
    if r >= 0.5 * np.pi:
        return alpha_v, alpha_u, r - 0.5 * np.pi
    return alpha_u, alpha_v, r


class TangentGeometry(Geometry):
    """Geometry of anisotropic models: the unnormalised half vector and the horizon mask as floats.

    The rotated components depend on the fitted rotation, so they are formed per call.
    """

    @cached_property
    def half_raw(self) -> FloatArray:
        """h = wi + wo, unnormalised (its direction is all the models use)."""
        return self.wi + self.wo

    @cached_property
    def hz_safe(self) -> FloatArray:
        """h_z, 1 where masked (h_z > 2e-12 above the horizon): a divisor that is never 0."""
        return np.where(self.mask, self.half_raw[:, 2], 1.0)

    def half_slopes(self, rotation: float) -> tuple[FloatArray, FloatArray]:
        """(h_u / h_z, h_v / h_z): the half vector's slopes along the rotated axes, 0 where masked."""
        hu, hv = rotated_xy(self.half_raw, rotation)
        z = self.hz_safe
        return np.where(self.mask, hu / z, 0.0), np.where(self.mask, hv / z, 0.0)

    def direction_slopes(self, side: str, rotation: float) -> tuple[FloatArray, FloatArray]:
        """(w_u / w_z, w_v / w_z) of wi (side "i") or wo ("o"), 0 where masked."""
        w = self.wi if side == "i" else self.wo
        wu, wv = rotated_xy(w, rotation)
        z = np.where(self.mask, w[:, 2], 1.0)
        return np.where(self.mask, wu / z, 0.0), np.where(self.mask, wv / z, 0.0)


class AnisotropicMicrofacetGeometry(MicrofacetGeometry, TangentGeometry):
    """The microfacet geometry (Fresnel arguments, 1/(4 cos cos)) and the tangent frame's slopes."""
