"""The empirical model: a stored measurement itself, evaluable at any direction pair.

So that reports and comparisons treat a measurement and its fits the same way, a measurement is
wrapped as a :class:`~brdfdb.models.base.Model` with no parameters. Isotropic data is
interpolated in Rusinkiewicz (1998) half/difference coordinates, where specular and retro
features are aligned with the axes:

* on the MERL grid (Matusik et al. 2003), trilinear interpolation between bin centres in index
  space (the theta_h index is sqrt-spaced, as in the grid), phi_d periodic with period pi;
* for scattered samples, linear interpolation over a Delaunay tessellation of the embedding (up
  to LINEAR_MAX_SAMPLES samples), else and outside it inverse-distance weighting of the k nearest
  samples in the embedding
  (theta_h, theta_d, sin theta_h sin theta_d cos 2 phi_d): reciprocity (phi_d ~ phi_d + pi) and
  bilateral symmetry (phi_d ~ -phi_d) leave cos 2 phi_d, and its weight vanishes where phi_d has
  no meaning (theta_d = 0, and theta_h = 0 for isotropic data). A sample point is reproduced
  exactly.

Anisotropic data (``Measurement.isotropic`` false) keeps its four dimensions: on the UTIA grid
(Filip & Vavra 2014) the quadrilinear look-up of :mod:`brdfdb.tabulated.utia`; scattered
samples by inverse-distance weighting of the k nearest in the embedding (wi, wo) of R^6, where
distance is the chord distance of both directions (no Delaunay tessellation: in six dimensions
it costs far too much), 3D coordinates being kept for isotropic data where they are enough.

A measurement whose file defines its own continuous BRDF (an RGL ``.bsdf`` file: the warped
parameterisation of Dupuy & Jakob 2018) is evaluated exactly through that table instead, when
the caller passes it (:func:`brdfdb.io.source_table` makes it from the store's source bytes).

Invalid (masked) samples never contribute; where no valid neighbour exists the value is 0.
Directions below the horizon evaluate to 0 through the shared mask.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from brdfdb.errors import BrdfdbError
from brdfdb.geometry import angles_to_directions, isotropic_embedding
from brdfdb.grids import MERL_PHI_D, MERL_SHAPE, MERL_THETA_D, MERL_THETA_H, merl_position
from brdfdb.measurement import Measurement
from brdfdb.models.base import Geometry, Model, ParamValues
from brdfdb.safemath import FloatArray
from brdfdb.tabulated.utia import N_SAMPLES as UTIA_SIZE
from brdfdb.tabulated.utia import UTIATable


class Table(Protocol):
    """A file's own BRDF (e.g. :class:`brdfdb.tabulated.rgl.RGLTable`)."""

    def eval(self, wi: FloatArray, wo: FloatArray) -> FloatArray:
        """f(wi, wo), (N, C) in sr^-1, 0 below the horizon."""

#: Neighbours used by inverse-distance weighting of scattered samples.
NEIGHBOURS = 8
#: Distances below this (radians, in the embedding) count as "at the sample": exact reproduction.
SAME_POINT = 1e-9
#: Scattered measurements up to this many samples are interpolated linearly over a Delaunay
#: tessellation of the embedding (inverse-distance weighting outside its hull). Sparse data needs
#: it: IDW draws flat patches around each sample and a highlight between them as a star (4x the
#: error of linear interpolation on a Blinn-Phong lobe sampled as Cornell's ASTM files are).
#: Denser grids are fine under IDW, and a tessellation of them costs seconds.
LINEAR_MAX_SAMPLES = 50_000


class Empirical(Model):
    """A measurement as a BRDF (no parameters); build it with :meth:`from_measurement`."""

    name = "empirical"
    variant = "interpolated"
    title = "Measurement (interpolated)"
    category = "empirical"
    reference = "Rusinkiewicz 1998 half/difference coordinates; MERL grid of Matusik et al. 2003"
    params = ()
    normalization = "none"
    specular_lobe = "measured"

    def __init__(self, measurement: Measurement | None = None, table: Table | None = None) -> None:
        self.measurement = measurement
        self._tree = None
        self._linear = None  # False: not available for this measurement
        self._table = table

    @classmethod
    def from_measurement(cls, m: Measurement, table: Table | None = None) -> Empirical:
        """The measurement as a BRDF; with the file's own ``table`` (RGL), evaluated through it exactly."""
        return cls(m, table)

    def lobes(self, params: ParamValues, geom: Geometry) -> dict[str | None, FloatArray]:
        if self.measurement is None:
            raise BrdfdbError("the empirical model needs a measurement (Empirical.from_measurement)")
        if self._table is not None:
            return {None: self._table.eval(geom.wi, geom.wo)}
        m = self.measurement
        if m.grid == "merl":
            return {None: self._merl_trilinear(geom.wi, geom.wo)}
        if m.grid == "utia" and m.n_samples == UTIA_SIZE:
            return {None: UTIATable(m.values, m.valid).eval(geom.wi, geom.wo)}
        if not m.isotropic:
            return {None: self._scattered_idw(geom.wi, geom.wo)[0]}
        return {None: self._scattered(geom.wi, geom.wo)}

    def _embedding(self, wi: FloatArray, wo: FloatArray) -> FloatArray:
        """3D half/difference coordinates for isotropic data, (wi, wo) in R^6 otherwise."""
        if self.measurement.isotropic:
            return isotropic_embedding(wi, wo)
        return np.hstack([np.atleast_2d(wi), np.atleast_2d(wo)])

    def _linear_interpolator(self):
        """Linear interpolation over the Delaunay tessellation of the fully valid samples, or None."""
        if self._linear is None:
            self._linear = False
            m = self.measurement
            ok = m.valid.all(axis=1)
            if 4 <= int(ok.sum()) <= LINEAR_MAX_SAMPLES:
                from scipy.interpolate import LinearNDInterpolator
                from scipy.spatial import QhullError

                wi, wo = angles_to_directions(m.angles[ok])
                try:
                    self._linear = LinearNDInterpolator(isotropic_embedding(wi, wo), m.values[ok],
                                                        fill_value=np.nan)
                except (QhullError, ValueError):  # degenerate (e.g. flat) sample sets: IDW alone
                    self._linear = False
        return self._linear or None

    def _scattered(self, wi: FloatArray, wo: FloatArray) -> FloatArray:
        """Linear where the tessellation covers the point (and no sample sits on it), else IDW."""
        out, at_sample = self._scattered_idw(wi, wo)
        linear = self._linear_interpolator()
        if linear is not None:
            lin = linear(isotropic_embedding(wi, wo))
            use = np.isfinite(lin).all(axis=1) & ~at_sample
            out[use] = lin[use]
        return out

    def _merl_trilinear(self, wi: FloatArray, wo: FloatArray) -> FloatArray:
        m = self.measurement
        values = m.values.reshape(*MERL_SHAPE, -1)
        valid = m.valid.reshape(*MERL_SHAPE, -1).astype(np.float64)
        u, v, w = merl_position(wi, wo)
        # continuous index coordinates, bin centres at integers
        u = np.clip(u - 0.5, 0, MERL_THETA_H - 1)
        v = np.clip(v - 0.5, 0, MERL_THETA_D - 1)
        w = w - 0.5
        i0, j0, k0 = np.floor(u).astype(int), np.floor(v).astype(int), np.floor(w).astype(int)
        fu, fv, fw = u - i0, v - j0, w - k0
        i1, j1 = np.minimum(i0 + 1, MERL_THETA_H - 1), np.minimum(j0 + 1, MERL_THETA_D - 1)
        k0, k1 = np.mod(k0, MERL_PHI_D), np.mod(k0 + 1, MERL_PHI_D)
        num = np.zeros((wi.shape[0], values.shape[-1]))
        den = np.zeros_like(num)
        for ii, wu in ((i0, 1 - fu), (i1, fu)):
            for jj, wv in ((j0, 1 - fv), (j1, fv)):
                for kk, ww in ((k0, 1 - fw), (k1, fw)):
                    weight = (wu * wv * ww)[:, None] * valid[ii, jj, kk]
                    num += weight * values[ii, jj, kk]
                    den += weight
        return np.divide(num, den, out=np.zeros_like(num), where=den > 0)

    def _scattered_idw(self, wi: FloatArray, wo: FloatArray) -> tuple[FloatArray, np.ndarray]:
        """IDW values and whether each point sits on a sample (reproduced exactly)."""
        from scipy.spatial import cKDTree

        m = self.measurement
        if self._tree is None:
            self._tree = cKDTree(self._embedding(*angles_to_directions(m.angles)))
        k = min(NEIGHBOURS, m.n_samples)
        dist, idx = self._tree.query(self._embedding(wi, wo), k=k)
        dist, idx = dist.reshape(len(wi), k), idx.reshape(len(wi), k)
        exact = dist < SAME_POINT
        weight = np.where(exact.any(axis=1, keepdims=True), exact.astype(float),
                          1.0 / np.maximum(dist, SAME_POINT) ** 2)
        weight = weight[:, :, None] * m.valid[idx]
        num = (weight * m.values[idx]).sum(axis=1)
        den = weight.sum(axis=1)
        return np.divide(num, den, out=np.zeros_like(num), where=den > 0), exact.any(axis=1)
