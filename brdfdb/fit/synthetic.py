"""Synthetic measurements with known parameters and noise, for tests, calibration and benches.

The noise follows the fitter's likelihood (:mod:`brdfdb.fit.likelihood`) under the default
``l2`` metric: normal on f cos(theta_i) with standard deviation sigma, i.e. sigma / cos(theta_i)
on f, plus optionally a signal-proportional part rel_sigma f (the ``mixed`` noise model,
sd^2 = sigma^2 + (rel_sigma f cos(theta_i))^2 on f cos(theta_i)). Noisy values below zero are
kept and marked valid, so that the noise stays unbiased.
"""

from __future__ import annotations

import numpy as np

from brdfdb.geometry import directions_to_angles
from brdfdb.grids import merl_directions, merl_solid_angle_weights
from brdfdb.measurement import Channels, Measurement, SourceInfo
from brdfdb.models.base import Model, ParamValues
from brdfdb.safemath import FloatArray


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
