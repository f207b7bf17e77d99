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

from brdfdb.defaults import MAX_THETA_DEG
from brdfdb.errors import BrdfdbError
from brdfdb.evaluation.metrics import Metric, Scales, data_scale
from brdfdb.grids import MERL_SIZE, merl_solid_angle_weights
from brdfdb.measurement import Measurement
from brdfdb.records.warnings import FitWarning, WarningKind, register
from brdfdb.safemath import FloatArray
from brdfdb.spectral import to_rgb

if TYPE_CHECKING:
    from brdfdb.models.base import Geometry, Model

#: Tolerance of the angle cut: instruments round, e.g. Cornell's 80-degree rows read 79.99998
#: and another file could read 80.00002 for the same nominal angle.
ANGLE_TOL_DEG = 1e-3
#: Tolerance when matching a requested band to a stored wavelength (nm).
BAND_TOL_NM = 0.5

WEIGHTINGS = ("auto", "unit", "solid-angle")

#: A measured BRDF above this (sr^-1) is no reflectance. The BRDF is f_r = dL_r / dE_i
#: (Nicodemus et al. 1977, NBS Monograph 160), so a goniometer whose detector subtends a solid
#: angle Omega reads a perfect mirror as rho / (Omega cos theta_o): 1e12 sr^-1 needs Omega <
#: 1e-12 sr, an aperture under 1e-4 degrees, far finer than any instrument's. Float64 residuals
#: of values this size stay finite even squared (the l2 metric).
OUTLIER_MAX_SR = 1e12
#: A value over this multiple of its channel's median (of positive valid values) is no data
#: either. The shared real measurements peak at most 2.4e6 times their median (RGL
#: cc_ibiza_sunset: 8.3e3 sr^-1 over 3.5e-3; Cornell cayman 2.8e5): 1e10 leaves over three
#: decades of margin above that.
OUTLIER_MEDIAN_MULTIPLE = 1e10


@dataclass
class FitData:
    """The kept samples of one measurement, ready for a fit.

    ``wi``, ``wo`` (N, 3); ``y`` (N, C) data in sr^-1 (0 where masked; negative values are kept
    as the file has them); ``valid`` (N, C); ``w`` (N,) sample weights with mean 1 over the kept
    samples; ``cos_i`` (N,); ``noise_w`` (N, C) relative inverse noise variances of a
    heteroscedastic noise model (:mod:`brdfdb.fit.likelihood`), None when the noise is equal.
    A metric that needs non-negative values leaves the negative entries out
    (:meth:`~brdfdb.evaluation.metrics.Metric.usable`): ``w_usable`` and ``metric_arrays`` are per metric.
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
    noise_w: FloatArray | None = None
    #: Warnings about the values themselves, found while preparing (gross outliers left out).
    value_warnings: tuple[FitWarning, ...] = ()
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
        """w v / sum w v (N, C) over every valid entry (the linear metrics' weights), cached."""
        if "wv_norm" not in self._cache:
            wv = self.w_valid
            self._cache["wv_norm"] = wv / max(float(wv.sum()), 1e-300)
        return self._cache["wv_norm"]

    def w_usable(self, metric: Metric) -> FloatArray:
        """w v (N, C) with the entries ``metric`` cannot use set to 0 (e.g. negatives under log)."""
        ok = metric.usable(self.y)
        return self.w_valid if ok is None else self.w_valid * ok

    def wv_norm_of(self, metric: Metric) -> FloatArray:
        """w v u / sum w v u (N, C) for the metric's usable entries u, cached."""
        if not metric.nonnegative or self.n_negative == 0:
            return self.wv_norm
        key = ("wv_norm", metric.name)
        if key not in self._cache:
            wv = self.w_usable(metric)
            self._cache[key] = wv / max(float(wv.sum()), 1e-300)
        return self._cache[key]

    def n_unusable(self, metric: Metric) -> int:
        """Valid entries that ``metric`` leaves out (negative values under log and cbrt)."""
        ok = metric.usable(self.y)
        return 0 if ok is None else int(np.count_nonzero(self.valid & ~ok))

    @property
    def n_negative(self) -> int:
        """Valid entries below 0 (e.g. out-of-gamut RGB), kept as the file has them; cached."""
        return self.cached("n_negative", lambda: int(np.count_nonzero(self.valid & (self.y < 0.0))))

    def phi_y(self, metric: Metric) -> FloatArray:
        """phi(y) (N, C) of the metric, cached."""
        key = ("phi", metric.name)
        if key not in self._cache:
            self._cache[key] = metric.transform(self.y, self.cos_i, self.scales())
        return self._cache[key]

    def metric_arrays(self, metric: Metric) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(w v / sum w v, phi(y), omega = w v phi'(y)^2 / sum w v), each (N, C), cached."""
        key = ("omega", metric.name)
        wv = self.wv_norm_of(metric)
        if key not in self._cache:
            self._cache[key] = wv * metric.slope(self.y, self.cos_i, self.scales()) ** 2
        return wv, self.phi_y(metric), self._cache[key]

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
        """w_n v_nc (N, C), times the noise model's inverse variances when there is one; cached
        (read by every error evaluation; :meth:`reweighted` data sets start without it)."""
        def make() -> FloatArray:
            wv = self.w[:, None] * self.valid
            return wv if self.noise_w is None else wv * self.noise_w
        return self.cached("w_valid", make)

    def scales(self) -> Scales:
        if "scales" not in self._cache:
            wv = self.w[:, None] * self.valid
            fc = self.y * self.cos_i[:, None]
            self._cache["scales"] = Scales(data_scale(self.y, wv), data_scale(fc, wv))
        return self._cache["scales"]

    def take(self, rows: np.ndarray, weight_factor: FloatArray | None = None) -> FitData:
        """The subset of rows (e.g. a subsample), weights optionally multiplied."""
        w = self.w[rows] if weight_factor is None else self.w[rows] * weight_factor
        return replace(self, wi=self.wi[rows], wo=self.wo[rows], y=self.y[rows],
                       valid=self.valid[rows], w=w,
                       noise_w=None if self.noise_w is None else self.noise_w[rows])

    def reweighted(self, noise_w: FloatArray) -> FitData:
        """The same samples under a noise model's inverse variances ``noise_w`` (N, C).

        The data's scales (the ``rel`` metric's RMS) and the geometry stay those of the data, so
        the metric's transform is unchanged: only the weights of the residuals differ.
        """
        out = replace(self, noise_w=np.asarray(noise_w, dtype=np.float64))
        for key, value in self._cache.items():
            if key in ("scales", "n_negative") or (isinstance(key, tuple) and key[0] in ("geometry", "phi")):
                out._cache[key] = value
        return out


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
    if len(set(cols)) < len(cols):
        raise BrdfdbError(f"--bands: {bands.strip()[:60]!r} names a band twice; name each band once")
    cols.sort()  # a spectrum's bands are in increasing wavelength, however they were asked for
    sub = replace(m, values=m.values[:, cols], valid=m.valid[:, cols],
                  channels=type(m.channels).spectral([wl[c] for c in cols]))
    return sub, tuple(wl[c] for c in cols)


def parse_band(text: str) -> float:
    """One --bands item in nm (``550``, ``550nm``, ``550.5 nm``); anything else, NaN and
    infinities included, is the user's one-line error."""
    item = text.strip()
    try:
        want = float(item.lower().removesuffix("nm").strip())
    except ValueError:
        want = float("nan")
    if not np.isfinite(want) or want <= 0.0:
        raise BrdfdbError(f"--bands: {item[:40]!r} is not a wavelength in nm (e.g. 550, 450,550,650 or all)")
    return want


def _band_column(name: str, wl: tuple[float, ...], text: str) -> int:
    want = parse_band(text)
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


def prepare_data(m: Measurement, bands: str | None = None, max_theta_deg: float = MAX_THETA_DEG,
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
    y, valid = sub.values[keep], sub.valid[keep]
    outliers = find_gross_outliers(y, valid)
    notes: tuple[FitWarning, ...] = ()
    if outliers.any():
        rows = np.flatnonzero(keep)[np.flatnonzero(outliers.any(axis=1))]
        notes = (gross_outliers(int(np.count_nonzero(outliers)), int(np.count_nonzero(valid)), rows.tolist(),
                                float(np.max(np.abs(y[outliers]))), OUTLIER_MAX_SR, OUTLIER_MEDIAN_MULTIPLE),)
        valid = valid & ~outliers
        if not valid.any():
            raise BrdfdbError(f"{m.name}: every valid value is a gross outlier (above "
                              f"{OUTLIER_MAX_SR:g} sr^-1 or not finite): no reflectance to fit; check the "
                              "file's value unit")
    return FitData(name=m.name, wi=wi[keep], wo=wo[keep], y=np.where(valid, y, 0.0), valid=valid,
                   w=w / w.mean(), channels=tuple(sub.channels.names), bands_nm=bands_nm, weighting=used,
                   n_source=m.n_samples, n_angle_cut=int(m.n_samples - np.count_nonzero(keep)),
                   max_theta_deg=max_theta_deg, value_warnings=notes)


def find_gross_outliers(y: FloatArray, valid: np.ndarray) -> np.ndarray:
    """(N, C) mask of valid entries that cannot be a measured reflectance: not finite (e.g. a
    colour conversion overflowed), above OUTLIER_MAX_SR, or above OUTLIER_MEDIAN_MULTIPLE times
    the median of their channel's positive valid values (a robust centre: one outlier among
    many values cannot move it)."""
    a = np.abs(np.where(valid, y, 0.0))
    with np.errstate(invalid="ignore"):
        bad = valid & (~np.isfinite(y) | (a > OUTLIER_MAX_SR))
        for c in range(y.shape[1]):
            pos = valid[:, c] & (a[:, c] > 0.0) & ~bad[:, c]
            if pos.any():
                bad[:, c] |= valid[:, c] & (a[:, c] > OUTLIER_MEDIAN_MULTIPLE * float(np.median(a[pos, c])))
    return bad


def check_usable(data: FitData, metric: Metric) -> None:
    """A one-line error when the metric can use none of the valid values (all negative)."""
    ok = metric.usable(data.y)
    if ok is not None and np.any(data.valid) and not np.any(data.valid & ok):
        raise BrdfdbError(f"{data.name}: every valid value is negative; the {metric.name} metric needs "
                          "non-negative values (use --metric l2 or rel)")


# -- Warnings raised here -----------------------------------------------------------------------

def value_warnings(data: FitData, metric: Metric) -> list[FitWarning]:
    """Warnings about the data's values: gross outliers left out, negative entries."""
    return [*data.value_warnings, *negative_value_warnings(data, metric)]


def negative_value_warnings(data: FitData, metric: Metric) -> list[FitWarning]:
    """Say how many valid entries are negative and whether this metric leaves them out."""
    if not data.n_negative:
        return []
    return [negative_values(data.n_negative, int(np.count_nonzero(data.valid)), metric.name,
                            metric.nonnegative)]


# -- the warnings raised here: each code's plain words, and the function that builds it ---------

_K = WarningKind
register(
    _K("gross-outliers",
       "{n_outliers} of {n_valid} valid data values ({samples}; the largest {largest:.3g} sr^-1) are "
       "beyond anything a measured reflectance can be: above {bound:g} sr^-1, or more than {multiple:g} "
       "times their channel's median. They are almost surely damaged or mis-scaled entries of the file, "
       "and were left out of this fit: kept in, one such value outweighs all the others and the fit "
       "collapses (every coefficient at 0).",
       "Check the file at those samples (brdfdb show NAME); if it is wrong there, correct it and ingest "
       "it again (brdfdb ingest FILE --name NAME --replace)."),
    _K("negative-values",
       "Negative values are not light: they come from a colour outside the RGB working space "
       "(a saturated spectrum converted to RGB gives a negative channel) or from noise around 0. "
       "{use}",
       "{advice}"),
)


def gross_outliers(n_outliers: int, n_valid: int, samples: list[int], largest: float, bound: float,
                   multiple: float) -> FitWarning:
    """Values left out of a fit as gross outliers; ``samples`` are 0-based sample indices."""
    shown = ", ".join(str(k + 1) for k in samples[:5]) + (", ..." if len(samples) > 5 else "")
    where = f"sample{'s' if len(samples) > 1 else ''} {shown}"
    return FitWarning("gross-outliers",
                      {"n_outliers": n_outliers, "n_valid": n_valid, "samples": where, "largest": largest,
                       "bound": bound, "multiple": multiple},
                      f"{n_outliers} gross outlier value(s) left out of the fit ({where}, the largest "
                      f"{largest:.3g} sr^-1): above {bound:g} sr^-1 or {multiple:g} times the channel median")


def negative_values(n_negative: int, n_valid: int, metric: str, masks_them: bool) -> FitWarning:
    share = n_negative / max(n_valid, 1)
    head = (f"{n_negative:,} of {n_valid:,} valid values ({100.0 * share:.1f}%) are negative "
            "(out-of-gamut colour, or noise around 0)")
    if masks_them:
        use = (f"The {metric} metric cannot use them, so this fit and its {metric} error leave them out.")
        advice = "Fit with --metric l2 or --metric rel to use every value."
        text = (f"{head}: the {metric} metric cannot use them, so this fit and its {metric} error "
                "leave them out; fit with --metric l2 or rel to use them")
    else:
        use = f"This {metric} fit uses them as they are; the log and cbrt errors leave them out."
        advice = ""
        text = f"{head}: this {metric} fit uses them as they are; the log and cbrt errors leave them out"
    return FitWarning("negative-values", {"n_negative": n_negative, "n_valid": n_valid, "share": share,
                                          "metric": metric, "use": use, "advice": advice}, text)
