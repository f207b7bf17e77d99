"""Synthetic measurements with known parameters and noise, for tests, calibration and benches.

The noise follows the fitter's likelihood (:mod:`brdfdb.fit.likelihood`) under the default
``l2`` metric: normal on f cos(theta_i) with standard deviation sigma, i.e. sigma / cos(theta_i)
on f, plus optionally a signal-proportional part rel_sigma f (the ``mixed`` noise model,
sd^2 = sigma^2 + (rel_sigma f cos(theta_i))^2 on f cos(theta_i)). Noisy values below zero are
kept and marked valid, so that the noise stays unbiased.
"""

from __future__ import annotations

import numpy as np

from brdfdb.defaults import MAX_THETA_DEG
from brdfdb.geometry import directions_to_angles, mirror, normalize, spherical_to_vector
from brdfdb.grids import merl_directions, merl_solid_angle_weights
from brdfdb.measurement import Channels, Measurement, SourceInfo
from brdfdb.models.base import Model, ParamValues
from brdfdb.safemath import FloatArray

#: Largest polar angle of generated directions (degrees): inside the fitter's default cut.
SYNTHETIC_MAX_THETA_DEG = MAX_THETA_DEG - 1.0


def random_directions(n: int, rng: np.random.Generator, specular_share: float = 0.5,
                      max_theta_deg: float = SYNTHETIC_MAX_THETA_DEG) -> tuple[FloatArray, FloatArray]:
    """n direction pairs: wi uniform in solid angle up to max_theta; a share of wo placed close
    to the mirror direction (offsets log-uniform from 1e-4 to 0.5 rad) so sharp lobes are seen.
    """
    cmin = np.cos(np.radians(max_theta_deg))
    def uniform(k: int) -> FloatArray:
        return spherical_to_vector(np.arccos(rng.uniform(cmin, 1.0, k)), rng.uniform(0, 2 * np.pi, k))

    wi = uniform(n)
    wo = uniform(n)
    k = round(specular_share * n)
    if k:
        peak = mirror(wi[:k])
        offset = 10.0 ** rng.uniform(-4, np.log10(0.5), k)
        perp = normalize(np.cross(peak, rng.standard_normal((k, 3))))
        cand = normalize(peak * np.cos(offset)[:, None] + perp * np.sin(offset)[:, None])
        ok = cand[:, 2] >= cmin
        wo[:k][ok] = cand[ok]
    return wi, wo


def synthetic_measurement(model: Model, params: ParamValues, wi: FloatArray, wo: FloatArray,
                          sigma: float, rng: np.random.Generator, name: str = "synthetic",
                          channels: Channels | None = None, grid: str = "scattered",
                          weights: FloatArray | None = None, rel_sigma: float = 0.0) -> Measurement:
    """A Measurement of ``model`` at ``params`` plus normal noise sigma on f cos(theta_i) and,
    independent of it, rel_sigma f on f."""
    f = model.eval(params, wi, wo)
    cos_i = np.maximum(wi[:, 2], 1e-3)
    y = f + sigma * rng.standard_normal(f.shape) / cos_i[:, None]
    if rel_sigma:
        y = y + rel_sigma * f * rng.standard_normal(f.shape)
    ch = channels or (Channels.rgb() if f.shape[1] == 3 else Channels(names=tuple(f"c{i}" for i in
                                                                                  range(f.shape[1]))))
    return Measurement(name=name, angles=directions_to_angles(wi, wo), values=y,
                       valid=np.ones(y.shape, dtype=bool), channels=ch,
                       source=SourceInfo(file_name=f"{name} (synthetic)", format="synthetic"),
                       grid=grid, weights=weights)


def merl_measurement(model: Model, params: ParamValues, sigma: float, rng: np.random.Generator,
                     name: str = "synthetic-merl") -> Measurement:
    """A synthetic material on the full MERL grid (1,458,000 pairs x RGB), solid-angle weighted."""
    wi, wo = merl_directions()
    return synthetic_measurement(model, params, wi, wo, sigma, rng, name=name, channels=Channels.rgb(),
                                 grid="merl", weights=merl_solid_angle_weights())
