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

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from brdfdb.geometry import distinct_rows
from brdfdb.models.base import Geometry, Param
from brdfdb.models.distributions import ALPHA_MIN
from brdfdb.models.microfacet import MicrofacetGeometry
from brdfdb.safemath import COS_EPSILON, FloatArray

#: The parameter pairs of a tangent frame, u axis first, that a quarter turn of the rotation swaps
#: (module notes): the roughnesses of the microfacet and Ward models, Ashikhmin-Shirley's exponents.
AXIS_PAIRS: tuple[tuple[str, str], ...] = (("alpha_u", "alpha_v"), ("n_u", "n_v"))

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


def rotated_slopes(slopes: tuple[FloatArray, FloatArray], rotation: float) -> tuple[FloatArray, FloatArray]:
    """Slopes (s_x, s_y) = (w_x, w_y) / w_z turned into the frame of ``rotation``: (s_u, s_v).

    The same as the rotated components divided by w_z (the rotation is linear), each product
    rounded once as in :func:`rotated_xy`.
    """
    c, s = np.cos(rotation), np.sin(rotation)
    sx, sy = slopes
    su = c * sx
    su += s * sy
    sv = c * sy
    sv -= s * sx
    return su, sv


class TangentGeometry(Geometry):
    """Geometry of anisotropic models: the unnormalised half vector and the horizon mask as floats.

    The slopes of the half vector and of each direction in the unturned frame are cached; a call
    only turns them by the fitted rotation (two products and a sum per component).
    """

    @cached_property
    def half_raw(self) -> FloatArray:
        """h = wi + wo, unnormalised (its direction is all the models use)."""
        return self.wi + self.wo

    @cached_property
    def hz_safe(self) -> FloatArray:
        """h_z, 1 where masked (h_z > 2e-12 above the horizon): a divisor that is never 0."""
        return np.where(self.mask, self.half_raw[:, 2], 1.0)

    @cached_property
    def slopes_h(self) -> tuple[FloatArray, FloatArray]:
        """(h_x / h_z, h_y / h_z), 0 where masked."""
        h, z = self.half_raw, self.hz_safe
        return np.where(self.mask, h[:, 0] / z, 0.0), np.where(self.mask, h[:, 1] / z, 0.0)

    @cached_property
    def sides(self) -> dict[str, DirectionSlopes]:
        """The slopes of wi ("i") and wo ("o"), each over its distinct directions."""
        return {"i": DirectionSlopes.of(self.wi), "o": DirectionSlopes.of(self.wo)}

    def half_slopes(self, rotation: float) -> tuple[FloatArray, FloatArray]:
        """(h_u / h_z, h_v / h_z): the half vector's slopes along the rotated axes, 0 where masked."""
        return rotated_slopes(self.slopes_h, rotation)

    def direction_slopes(self, side: str, rotation: float) -> tuple[FloatArray, FloatArray]:
        """(w_u / w_z, w_v / w_z) of wi (side "i") or wo ("o") over that side's distinct
        directions (:meth:`DirectionSlopes.expand` maps a quantity of them back to the pairs); 0
        below the horizon."""
        return rotated_slopes(self.sides[side].slopes, rotation)

    def expand(self, side: str, values: FloatArray) -> FloatArray:
        """A quantity of ``side``'s distinct directions, per pair."""
        return self.sides[side].expand(values)


@dataclass(frozen=True)
class DirectionSlopes:
    """Slopes (w_x / w_z, w_y / w_z) of one side's distinct directions (0 for w_z <= COS_EPSILON:
    every pair they belong to is masked) and the map back to the pairs (None: one per pair)."""

    slopes: tuple[FloatArray, FloatArray]
    inverse: np.ndarray | None

    @classmethod
    def of(cls, w: FloatArray) -> DirectionSlopes:
        distinct = distinct_rows(w)
        rows, inverse = (w, None) if distinct is None else distinct
        up = rows[:, 2] > COS_EPSILON
        z = np.where(up, rows[:, 2], 1.0)
        return cls((np.where(up, rows[:, 0] / z, 0.0), np.where(up, rows[:, 1] / z, 0.0)), inverse)

    def expand(self, values: FloatArray) -> FloatArray:
        return values if self.inverse is None else np.take(values, self.inverse)


class AnisotropicMicrofacetGeometry(MicrofacetGeometry, TangentGeometry):
    """The microfacet geometry (Fresnel arguments, 1/(4 cos cos)) and the tangent frame's slopes."""
