"""The samples a fit sees: chosen channels, the angle cut, sample weights and the mask.

Defaults follow Ngan, Durand & Matusik (EGSR 2005, Sec. 4): samples with theta_i or theta_o
beyond 80 degrees are left out (grazing measurements are the least reliable), scattered samples
have unit weight and samples of a regular grid (MERL's) carry their solid-angle weight.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from brdfdb.errors import BrdfdbError
from brdfdb.fit.metrics import Metric, Scales, data_scale
from brdfdb.grids import MERL_SIZE, merl_solid_angle_weights
from brdfdb.measurement import Measurement
from brdfdb.safemath import FloatArray
from brdfdb.spectral import to_rgb

if TYPE_CHECKING:
    from brdfdb.models.base import Geometry, Model

#: Default angle cut (degrees) on both theta_i and theta_o (Ngan et al. 2005).
DEFAULT_MAX_THETA_DEG = 80.0
#: Tolerance of the angle cut: instruments round, e.g. Cornell's 80-degree rows read 79.99998
#: and another file could read 80.00002 for the same nominal angle.
ANGLE_TOL_DEG = 1e-3
#: Tolerance when matching a requested band to a stored wavelength (nm).
BAND_TOL_NM = 0.5

WEIGHTINGS = ("auto", "unit", "solid-angle")


@dataclass
class FitData:
    """The kept samples of one measurement, ready for a fit.

    ``wi``, ``wo`` (N, 3); ``y`` (N, C) data in sr^-1 (0 where masked); ``valid`` (N, C);
    ``w`` (N,) sample weights with mean 1 over the kept samples; ``cos_i`` (N,).
    """

    name: str
    wi: FloatArray
    wo: FloatArray
    y: FloatArray
    valid: np.ndarray
    w: FloatArray
    channels: tuple[str, ...]
    bands_nm: tuple[float, ...] | None
    weighting: str
    n_source: int  # samples in the measurement
    n_angle_cut: int  # samples left out by the angle cut
    max_theta_deg: float
    #: Per data set, shared by every model fitted to it: geometry by class, metric arrays.
    _cache: dict = field(init=False, default_factory=dict, repr=False, compare=False)

    def geometry(self, model: Model) -> Geometry:
        """model.prepare(wi, wo), one instance per geometry class for this data set: models with
        the same geometry class (Phong and Blinn-Phong) share its cached quantities."""
        geom = model.prepare(self.wi, self.wo)  # cheap: everything in it is computed lazily
        return self._cache.setdefault(("geometry", type(geom)), geom)

    def cached(self, key: str, make: Callable[[], Any]) -> Any:
        """make(), computed once per data set (quantities that do not depend on the model)."""
        if key not in self._cache:
            self._cache[key] = make()
        return self._cache[key]

    @property
    def wv_norm(self) -> FloatArray:
        """w v / sum w v (N, C), cached."""
        if "wv_norm" not in self._cache:
            wv = self.w_valid
            self._cache["wv_norm"] = wv / max(float(wv.sum()), 1e-300)
        return self._cache["wv_norm"]

    def phi_y(self, metric: Metric) -> FloatArray:
        """phi(y) (N, C) of the metric, cached."""
        key = ("phi", metric.name)
        if key not in self._cache:
            self._cache[key] = metric.transform(self.y, self.cos_i, self.scales())
        return self._cache[key]

    def metric_arrays(self, metric: Metric) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(w v / sum w v, phi(y), omega = w v phi'(y)^2 / sum w v), each (N, C), cached."""
        key = ("omega", metric.name)
        if key not in self._cache:
            self._cache[key] = self.wv_norm * metric.slope(self.y, self.cos_i, self.scales()) ** 2
        return self.wv_norm, self.phi_y(metric), self._cache[key]

    @property
    def cos_i(self) -> FloatArray:
        return self.wi[:, 2]

    @property
    def n(self) -> int:
        return int(self.wi.shape[0])

    @property
    def n_channels(self) -> int:
        return int(self.y.shape[1])

    @property
    def n_masked(self) -> int:
        """Masked (sample, channel) entries among the kept samples; they never enter the fit."""
        return int(self.valid.size - np.count_nonzero(self.valid))

    @property
    def w_valid(self) -> FloatArray:
        """w_n v_nc, (N, C)."""
        return self.w[:, None] * self.valid

    def scales(self) -> Scales:
        if "scales" not in self._cache:
            wv = self.w_valid
            fc = self.y * self.cos_i[:, None]
            self._cache["scales"] = Scales(data_scale(self.y, wv), data_scale(fc, wv))
        return self._cache["scales"]

    def take(self, rows: np.ndarray, weight_factor: FloatArray | None = None) -> FitData:
        """The subset of rows (e.g. a subsample), weights optionally multiplied."""
        w = self.w[rows] if weight_factor is None else self.w[rows] * weight_factor
        return replace(self, wi=self.wi[rows], wo=self.wo[rows], y=self.y[rows],
                       valid=self.valid[rows], w=w)


def select_channels(m: Measurement, bands: str | None) -> tuple[Measurement, tuple[float, ...] | None]:
    """The measurement on the channels to fit, and the band wavelengths (None for colour).

    ``bands`` is None (stored colour channels: RGB as stored, spectral data converted to linear
    sRGB through colour-science), ``"all"`` (every stored band), or comma-separated wavelengths
    in nm (``"550"``, ``"450,550,650"``).
    """
    if bands is None:
        return (m, None) if m.channels.wavelengths_nm is None else (to_rgb(m), None)
    wl = m.channels.wavelengths_nm
    if wl is None:
        raise BrdfdbError(f"{m.name}: --bands needs spectral data; channels are {m.channels.describe()}")
    if bands.strip().lower() == "all":
        return m, tuple(wl)
    cols = [_band_column(m.name, wl, text) for text in bands.split(",")]
    sub = replace(m, values=m.values[:, cols], valid=m.valid[:, cols],
                  channels=type(m.channels).spectral([wl[c] for c in cols]))
    return sub, tuple(wl[c] for c in cols)


def _band_column(name: str, wl: tuple[float, ...], text: str) -> int:
    try:
        want = float(text.strip().removesuffix("nm"))
    except ValueError:
        raise BrdfdbError(f"--bands: {text!r} is not a wavelength in nm (e.g. 550, or 'all')") from None
    k = int(np.argmin(np.abs(np.asarray(wl) - want)))
    if abs(wl[k] - want) > BAND_TOL_NM:
        raise BrdfdbError(f"{name}: no band at {want:g} nm; stored bands {wl[0]:g}-{wl[-1]:g} nm "
                          f"({len(wl)} bands)")
    return k


def sample_weights(m: Measurement, weighting: str) -> tuple[FloatArray, str]:
    """Per-sample weights (N,) and the weighting actually used."""
    if weighting not in WEIGHTINGS:
        raise BrdfdbError(f"unknown weighting {weighting!r}; choose one of {', '.join(WEIGHTINGS)}")
    if weighting == "unit" or (weighting == "auto" and m.grid == "scattered"):
        return np.ones(m.n_samples), "unit"
    if m.weights is not None:
        return np.asarray(m.weights, dtype=np.float64), "solid-angle"
    if m.grid == "merl" and m.n_samples == MERL_SIZE:
        return merl_solid_angle_weights(), "solid-angle"
    if weighting == "solid-angle":
        raise BrdfdbError(f"{m.name}: no solid-angle weights for grid {m.grid!r}; use --weighting unit")
    return np.ones(m.n_samples), "unit"


def prepare_data(m: Measurement, bands: str | None = None, max_theta_deg: float = DEFAULT_MAX_THETA_DEG,
                 weighting: str = "auto") -> FitData:
    """FitData of a measurement: channels chosen, angle cut applied, weights attached."""
    sub, bands_nm = select_channels(m, bands)
    w, used = sample_weights(sub, weighting)
    limit = np.radians(max_theta_deg + ANGLE_TOL_DEG)
    keep = (sub.angles[:, 0] <= limit) & (sub.angles[:, 2] <= limit) & (w > 0) & np.isfinite(w)
    if not np.any(keep & sub.valid.any(axis=1)):
        raise BrdfdbError(f"{m.name}: no valid samples with theta_i and theta_o <= {max_theta_deg:g} deg")
    wi, wo = sub.directions()
    w = w[keep]
    return FitData(name=m.name, wi=wi[keep], wo=wo[keep], y=sub.values[keep], valid=sub.valid[keep],
                   w=w / w.mean(), channels=tuple(sub.channels.names), bands_nm=bands_nm, weighting=used,
                   n_source=m.n_samples, n_angle_cut=int(m.n_samples - np.count_nonzero(keep)),
                   max_theta_deg=max_theta_deg)
