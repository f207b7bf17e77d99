"""The RGL material tables (Dupuy & Jakob 2018), evaluated at any direction pair.

The RGL database files (:mod:`brdfdb.io.rgl` reads them) hold the adaptive parameterisation of
Dupuy & Jakob, "An Adaptive Parameterization for Efficient Material Acquisition and Rendering",
ACM TOG 37(6) (SIGGRAPH Asia 2018): the reflectance is tabulated not on an angular grid but on
the unit square obtained by warping the microfacet normal through the inverse of the visible
normal distribution (VNDF) of the incident direction (Sec. 4-5 of the paper). Evaluating
f(wi, wo) therefore takes

1. the half vector m = normalize(wi + wo) and the unit coordinates
   u(theta) = sqrt(2 theta / pi), u(phi) = (phi + pi) / (2 pi) of m and of wi,
2. the inverse of the VNDF warp (a piecewise-bilinear marginal/conditional 2D distribution,
   ``Marginal2D::invert``), interpolated linearly over the incidence grid (phi_i, theta_i),
3. a bilinear look-up of the ``rgb`` table at the warped point, and
4. when the file's ``jacobian`` flag is set, the factor D(m) / (4 sigma(wi)) of the
   microfacet model (``ndf`` and projected area ``sigma`` tables), which gives f * cos(theta_o)
   (``powitacq_rgb.h``: "Evaluate f_r * cos"; Mitsuba's ``eval`` returns it as is), and
5. a division by cos(theta_o), since this project stores BRDF values (DESIGN.md).

Near grazing outgoing angles the tabulated f * cos does not always fall as fast as cos, so the
BRDF there can be large (e.g. tens of sr^-1 at theta_o = 89.9 deg for white paper); that is the
data's own interpolation, not an evaluation artefact.

This is a vectorised numpy port of RGL's ``brdf-loader`` (``powitacq_rgb.inl``, ``BRDF::eval``)
and of Mitsuba 3's ``measured`` plugin (``src/bsdfs/measured.cpp`` with
``include/mitsuba/core/distr_2d.h``); it agrees with Mitsuba 3 ``scalar_rgb`` to float32
round-off (see ``tests/tabulated/test_rgl.py``). Negative values are kept as the tables have them
(out-of-gamut spectra), as Mitsuba's ``measured`` returns them.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from brdfdb.geometry import above_horizon, normalize
from brdfdb.safemath import FloatArray, safe_asin, safe_div

#: Pairs evaluated per block, to bound temporary memory (~200 MB).
EVAL_CHUNK = 262_144


# ---------------------------------------------------------------------------------------------
# Piecewise-bilinear 2D tables conditioned on the incidence grid (Marginal2D)
# ---------------------------------------------------------------------------------------------

def _axis_weights(values: FloatArray, x: FloatArray) -> list[tuple[np.ndarray, FloatArray]]:
    """Linear interpolation over one parameter grid: [(index, weight), ...] per sample.

    Same interval search as Mitsuba's ``math::find_interval`` (last node strictly below x,
    clamped to [0, n-2]) and weight clamped to [0, 1], i.e. constant extrapolation.
    """
    n = values.size
    if n == 1:
        return [(np.zeros(x.shape, dtype=np.intp), np.ones_like(x))]
    idx = np.clip(np.searchsorted(values, x, side="left") - 1, 0, n - 2)
    p0, p1 = values[idx], values[idx + 1]
    w1 = np.clip(safe_div(x - p0, p1 - p0), 0.0, 1.0)
    return [(idx, 1.0 - w1), (idx + 1, w1)]


def _slice_weights(phi_values: FloatArray, theta_values: FloatArray, phi: FloatArray,
                   theta: FloatArray) -> list[tuple[np.ndarray, FloatArray]]:
    """(flat slice index, weight) pairs over the (phi_i, theta_i) grid, phi-major as stored."""
    n_theta = theta_values.size
    return [(ip * n_theta + it, wp * wt)
            for ip, wp in _axis_weights(phi_values, phi)
            for it, wt in _axis_weights(theta_values, theta)]


def _cell(u: FloatArray, size: int) -> tuple[np.ndarray, FloatArray]:
    """Patch index and fractional position of unit coordinates on a grid of ``size`` nodes."""
    s = np.clip(np.nan_to_num(u, nan=0.0), 0.0, 1.0) * (size - 1)  # a NaN must not become an index
    i = np.minimum(s.astype(np.intp), size - 2)
    return i, s - i


class _Table2D:
    """Values on a regular (H, W) node grid over [0,1]^2, one table per incidence slice.

    ``x`` (the last, contiguous axis, W nodes) is the theta coordinate and ``y`` the phi
    coordinate. With ``warp=True`` each slice is normalised to a density with unit integral
    and the conditional (per-row) and marginal CDFs of the bilinear interpolant are built, as
    in Mitsuba's ``Marginal2D<Float, D, true>``; they serve :meth:`invert`.
    """

    def __init__(self, data: np.ndarray, warp: bool) -> None:
        d = np.asarray(data, dtype=np.float64)
        self.h, self.w = d.shape[-2:]
        d = d.reshape(-1, self.h, self.w)
        if warp:
            # Integral of the linear interpolant along x, then along y (trapezoid rule).
            row_cdf = np.cumsum(0.5 * (d[:, :, 1:] + d[:, :, :-1]), axis=2) / (self.w - 1)
            self.cond = np.concatenate([np.zeros((d.shape[0], self.h, 1)), row_cdf], axis=2)
            rows = self.cond[:, :, -1]
            marg = np.cumsum(0.5 * (rows[:, 1:] + rows[:, :-1]), axis=1) / (self.h - 1)
            self.marg = np.concatenate([np.zeros((d.shape[0], 1)), marg], axis=1)
            norm = safe_div(1.0, self.marg[:, -1])
            d = d * norm[:, None, None]
            self.cond *= norm[:, None, None]
            self.marg *= norm[:, None]
        self.data = d

    def _corners(self, table: np.ndarray, slices: list[tuple[np.ndarray, FloatArray]],
                 iy: np.ndarray, ix: np.ndarray) -> tuple[FloatArray, ...]:
        """v00, v10, v01, v11 at cell (iy, ix), interpolated over the incidence slices."""
        out = [np.zeros(ix.shape) for _ in range(4)]
        for s, w in slices:
            for k, (dy, dx) in enumerate(((0, 0), (0, 1), (1, 0), (1, 1))):
                out[k] += w * table[s, iy + dy, ix + dx]
        return tuple(out)

    def eval(self, ux: FloatArray, uy: FloatArray,
             slices: list[tuple[np.ndarray, FloatArray]]) -> FloatArray:
        """Bilinear interpolation at (ux, uy) (Mitsuba ``Marginal2D::eval``)."""
        ix, fx = _cell(ux, self.w)
        iy, fy = _cell(uy, self.h)
        v00, v10, v01, v11 = self._corners(self.data, slices, iy, ix)
        return (1 - fy) * ((1 - fx) * v00 + fx * v10) + fy * ((1 - fx) * v01 + fx * v11)

    def invert(self, ux: FloatArray, uy: FloatArray,
               slices: list[tuple[np.ndarray, FloatArray]]) -> tuple[FloatArray, FloatArray]:
        """Inverse of the marginal/conditional warp: the point of [0,1]^2 that maps to (ux, uy).

        x: CDF of the bilinear density along x at fixed y, up to ux, over the row total;
        y: marginal CDF up to uy (Mitsuba ``Marginal2D::invert_continuous``).
        """
        ix, fx = _cell(ux, self.w)
        iy, fy = _cell(uy, self.h)
        v00, v10, v01, v11 = self._corners(self.data, slices, iy, ix)
        c0 = v00 + (v01 - v00) * fy
        c1 = v10 + (v11 - v10) * fy
        # Partial integral over the current patch, plus the CDF up to the patch's left edge.
        sx = fx * (c0 + (c1 - c0) * 0.5 * fx) / (self.w - 1)
        last = np.full_like(ix, self.w - 1)
        cond0, cond1, r0, r1 = (np.zeros(ix.shape) for _ in range(4))
        for s, w in slices:
            cond0 += w * self.cond[s, iy, ix]
            cond1 += w * self.cond[s, iy + 1, ix]
            r0 += w * self.cond[s, iy, last]
            r1 += w * self.cond[s, iy + 1, last]
        sx = safe_div(sx + cond0 + (cond1 - cond0) * fy, r0 + (r1 - r0) * fy)
        sy = fy * (r0 + (r1 - r0) * 0.5 * fy) / (self.h - 1)
        for s, w in slices:
            sy += w * self.marg[s, iy]
        return sx, sy


# ---------------------------------------------------------------------------------------------
# The material
# ---------------------------------------------------------------------------------------------

def _theta2u(theta: FloatArray) -> FloatArray:
    """Unit coordinate of an elevation, u = sqrt(2 theta / pi) (Dupuy & Jakob 2018, Sec. 5)."""
    return np.sqrt(np.maximum(theta, 0.0) * (2.0 / np.pi))


def _phi2u(phi: FloatArray) -> FloatArray:
    """Unit coordinate of an azimuth in [-pi, pi]: (phi + pi) / (2 pi)."""
    return (phi + np.pi) / (2.0 * np.pi)


def _elevation(d: FloatArray) -> FloatArray:
    """Polar angle of unit vectors, 2 asin(|d - z| / 2): accurate near the normal, unlike acos."""
    dist = np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2 + (d[..., 2] - 1.0) ** 2)
    return 2.0 * safe_asin(0.5 * dist)


def _mulsign_neg(a: FloatArray, b: FloatArray) -> FloatArray:
    """a * -sign(b), with the sign bit of b deciding (dr::mulsign_neg, used for folding)."""
    return np.where(np.signbit(b), a, -a)


class RGLTable:
    """The tables of one RGL material (RGB), evaluated at arbitrary direction pairs.

    ``theta_i`` / ``phi_i`` are the incidence grid (radians, increasing), ``ndf`` and ``sigma``
    (H, W) the microfacet tables, ``vndf`` (phi_i, theta_i, H, W) the warp, ``rgb``
    (phi_i, theta_i, 3, H, W) the values (f cos theta_o), ``jacobian`` whether D/(4 sigma) is
    applied and ``reduction`` (1, 2 or 4) the azimuthal symmetry of an anisotropic table (the
    phi_i range covers 360 / reduction degrees). The reader checks all of this
    (:class:`brdfdb.io.rgl.RGLMaterial`).
    """

    def __init__(self, theta_i: ArrayLike, phi_i: ArrayLike, ndf: ArrayLike, sigma: ArrayLike,
                 vndf: ArrayLike, rgb: ArrayLike, jacobian: bool, reduction: int = 1) -> None:
        self.theta_i = np.clip(np.asarray(theta_i, dtype=np.float64), 0.0, np.pi / 2)
        self.phi_i = np.asarray(phi_i, dtype=np.float64)
        self.jacobian = bool(jacobian)
        self.reduction = 1 if self.is_isotropic else int(reduction)
        self._ndf = _Table2D(np.asarray(ndf), warp=False)
        self._sigma = _Table2D(np.asarray(sigma), warp=False)
        self._vndf = _Table2D(np.asarray(vndf), warp=True)
        self._rgb = _Table2D(np.asarray(rgb), warp=False)  # slices ordered (phi_i, theta_i, channel)

    @property
    def is_isotropic(self) -> bool:
        """One or two azimuths of incidence: the tables depend on phi_o - phi_i only (as in
        brdf-loader and Mitsuba)."""
        return self.phi_i.size <= 2

    def _fold(self, wi: FloatArray, wo: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Map directions into the azimuth range the file covers (Mitsuba ``m_reduction``)."""
        if self.reduction < 2:
            return wi, wo
        sy = wi[:, 1]
        sx = wi[:, 0] if self.reduction == 4 else sy
        wi = np.stack([_mulsign_neg(wi[:, 0], sx), _mulsign_neg(wi[:, 1], sy), wi[:, 2]], axis=-1)
        wo = np.stack([_mulsign_neg(wo[:, 0], sx), _mulsign_neg(wo[:, 1], sy), wo[:, 2]], axis=-1)
        return wi, wo

    def eval(self, wi: ArrayLike, wo: ArrayLike) -> FloatArray:
        """BRDF (N, 3) in sr^-1 (not times cos) for unit vectors wi (to light), wo (to viewer).

        ``wi`` is the file's incidence direction (theta_i, phi_i); zero below the horizon.
        """
        wi = np.atleast_2d(np.asarray(wi, dtype=np.float64))
        wo = np.atleast_2d(np.asarray(wo, dtype=np.float64))
        out = np.zeros((wi.shape[0], 3))
        for start in range(0, wi.shape[0], EVAL_CHUNK):
            sl = slice(start, start + EVAL_CHUNK)
            out[sl] = self._eval_block(wi[sl], wo[sl])
        return out

    def _eval_block(self, wi: FloatArray, wo: FloatArray) -> FloatArray:
        ok = above_horizon(wi, wo)
        out = np.zeros((wi.shape[0], 3))
        if not np.any(ok):
            return out
        wi, wo = self._fold(wi[ok], wo[ok])
        m = normalize(wi + wo)
        theta_i, phi_i = _elevation(wi), np.arctan2(wi[:, 1], wi[:, 0])
        theta_m, phi_m = _elevation(m), np.arctan2(m[:, 1], m[:, 0])
        ux_m = _theta2u(theta_m)
        uy_m = _phi2u(phi_m - phi_i if self.is_isotropic else phi_m)
        uy_m = uy_m - np.floor(uy_m)  # wrap the relative azimuth into [0, 1)
        slices = _slice_weights(self.phi_i, self.theta_i, phi_i, theta_i)
        sx, sy = self._vndf.invert(ux_m, uy_m, slices)
        rgb = np.empty((wi.shape[0], 3))
        for c in range(3):
            rgb_slices = [(3 * s + c, w) for s, w in slices]
            rgb[:, c] = self._rgb.eval(sx, sy, rgb_slices)
        # The tables hold f * cos(theta_o) ("Evaluate f_r * cos", powitacq_rgb.h): divide it out.
        rgb /= wo[:, 2:3]
        if self.jacobian:
            none = [(np.zeros(ux_m.shape, dtype=np.intp), np.ones_like(ux_m))]
            ndf = self._ndf.eval(ux_m, uy_m, none)
            sigma = self._sigma.eval(_theta2u(theta_i), _phi2u(phi_i), none)
            rgb *= safe_div(ndf, 4.0 * sigma)[:, None]
        out[ok] = rgb
        return out
