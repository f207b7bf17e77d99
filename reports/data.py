"""What a report page shows, collected from the store: a material, its fits, and how to evaluate them.

Every figure compares a fit with the measurement on the fit's own channels (RGB by default; the
fitted spectral bands for ``--bands`` fits), through the empirical model
(:class:`~brdfdb.tabulated.empirical.Empirical`), so measurement and fits are evaluated the same way.
Scalar figures (lobes, polar cuts, residual maps) show luminance: Y of the linear RGB working
space for colour channels, the mean over bands for band fits.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from brdfdb.defaults import MAX_THETA_DEG
from brdfdb.evaluation.select import DEFAULT_TOLERANCE, RANK_METRIC, Candidate, rank, rank_error, select
from brdfdb.measurement import Measurement
from brdfdb.models.base import Model
from brdfdb.records import CatalogueEntry, FitRecord
from brdfdb.safemath import FloatArray
from brdfdb.tabulated.empirical import Empirical

__all__ = ["RANK_METRIC", "FitView", "Material", "incidence_angles", "luminance",
           "luminance_weights", "to_display_rgb"]
#: Most incidence angles a page shows (lobes, polar cuts); the measured ones, spread evenly.
MAX_INCIDENCE = 4
#: Two measured theta_i closer than this are the same nominal angle, degrees.
ANGLE_ROUND_DEG = 0.5


@dataclass
class FitView:
    """One stored fit, ready to evaluate."""

    id: int
    record: FitRecord
    model: Model
    trace: FloatArray | None = None
    chain: np.ndarray | None = None

    @property
    def key(self) -> str:
        return self.record.model

    @property
    def title(self) -> str:
        return f"{self.model.title}{self._on_bands()}"

    @property
    def short(self) -> str:
        """A label that fits a legend: the title's head and the variant, e.g. ``Phong classic``."""
        head = self.model.title.split(" (")[0]
        variant = self.model.variant
        label = head if variant in ("default", "") else f"{head} {variant.replace('_', ' ')}"
        return label + self._on_bands()

    def _on_bands(self) -> str:
        """'' for colour fits; the bands of a --bands fit, which is not comparable with a colour one."""
        b = self.bands
        if not b:
            return ""
        return f" @{b[0]:g} nm" if len(b) == 1 else f" @{len(b)} bands"

    @property
    def bands(self) -> tuple[float, ...] | None:
        return self.record.bands

    @property
    def error(self) -> float | None:
        """The error fits are ranked by (:func:`brdfdb.evaluation.select.rank_error`)."""
        return rank_error(self.record)

    @property
    def n_params(self) -> int:
        return self.record.n_params or len(self.model.params)

    def eval(self, wi: FloatArray, wo: FloatArray) -> FloatArray:
        """f (N, C) in sr^-1 on the fit's channels."""
        params = {k: np.asarray(v, dtype=np.float64) for k, v in self.record.params.items()}
        return np.asarray(self.model.eval(params, wi, wo), dtype=np.float64)


@dataclass
class Material:
    """A measurement and its fits, as one page shows them."""

    name: str
    summary: CatalogueEntry
    metadata: dict[str, str]
    measurement: Measurement
    fits: list[FitView] = field(default_factory=list)
    page: str = ""  # file name of its page, set by the site builder

    @cached_property
    def colour(self) -> Measurement:
        """The measurement on colour channels (spectral data through colour-science)."""
        from brdfdb.spectral import to_rgb

        return to_rgb(self.measurement)

    def reference(self, bands: tuple[float, ...] | None) -> Empirical:
        """The measurement as a model on the given channels (None: colour)."""
        cache = self.__dict__.setdefault("_refs", {})
        if bands not in cache:
            cache[bands] = Empirical.from_measurement(self._on_bands(bands))
        return cache[bands]

    def _on_bands(self, bands: tuple[float, ...] | None) -> Measurement:
        if bands is None:
            return self.colour
        from brdfdb.evaluation.data import select_channels

        return select_channels(self.measurement, ",".join(f"{b:g}" for b in bands))[0]

    def measured(self, wi: FloatArray, wo: FloatArray, bands: tuple[float, ...] | None = None) -> FloatArray:
        return np.asarray(self.reference(bands).eval({}, wi, wo), dtype=np.float64)

    @cached_property
    def incidence_deg(self) -> list[float]:
        """Measured incidence angles shown on the page (degrees), at most MAX_INCIDENCE."""
        return incidence_angles(self.measurement)

    @property
    def best(self) -> FitView | None:
        """The fit with the lowest error under RANK_METRIC (:func:`brdfdb.evaluation.select.rank`)."""
        ranked = rank(f.record for f in self.fits)
        return self._view(ranked[0]) if ranked else None

    @property
    def kept(self) -> tuple[FitView | None, str]:
        """The fit --select kept and why (or the same rule, :func:`brdfdb.evaluation.select.select`, under
        RANK_METRIC when no selection is stored)."""
        for f in self.fits:  # brdfdb fit --select stores its choice in every record it compared
            if f.record.selected:
                return f, f"brdfdb fit --select: {f.record.selection.reason or 'kept'}"
        ranked = [f for f in self.fits if f.error is not None]
        if not ranked:
            return None, "no fits"
        choice = select([Candidate.from_record(f.record, RANK_METRIC) for f in ranked], DEFAULT_TOLERANCE)
        pick = next(f for f in ranked if f.key == choice.chosen)
        return pick, (f"simplest model within {DEFAULT_TOLERANCE:.0%} of the best {RANK_METRIC} error "
                      "(no --select result stored)")

    def _view(self, record: FitRecord) -> FitView:
        return next(f for f in self.fits if f.record is record)


def incidence_angles(m: Measurement, limit: int = MAX_INCIDENCE) -> list[float]:
    """Distinct measured theta_i (degrees) up to the fitter's angle cut (MAX_THETA_DEG: beyond
    it they are grazing), thinned evenly to ``limit``."""
    ti = np.degrees(m.angles[:, 0])
    ti = ti[ti <= MAX_THETA_DEG + 1e-3]
    if ti.size == 0:
        return [0.0, 30.0, 60.0][:limit]
    uniq = np.unique(np.round(ti / ANGLE_ROUND_DEG) * ANGLE_ROUND_DEG)
    if uniq.size > 20:  # a dense or regular grid: no "measured" set to speak of
        uniq = np.array([0.0, 30.0, 45.0, 60.0, 75.0])
    if uniq.size <= limit:
        return [float(v) for v in uniq]
    pick = np.round(np.linspace(0, uniq.size - 1, limit)).astype(int)
    return [float(uniq[i]) for i in pick]


def luminance_weights(n_channels: int, rgb_space: str | None) -> FloatArray:
    """Weights w with Y = values @ w: the Y row of the RGB space, or the mean over channels."""
    if n_channels == 3 and rgb_space:
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import colour
        space = colour.RGB_COLOURSPACES.get(rgb_space)
        if space is not None:
            return np.asarray(space.matrix_RGB_to_XYZ[1], dtype=np.float64)
    return np.full(n_channels, 1.0 / max(n_channels, 1))


def luminance(values: FloatArray, bands: tuple[float, ...] | None,
              rgb_space: str | None = "sRGB") -> FloatArray:
    """(N,) luminance of (N, C) values on a fit's channels."""
    values = np.asarray(values, dtype=np.float64)
    return values @ luminance_weights(values.shape[-1], None if bands else rgb_space)


def to_display_rgb(values: FloatArray, bands: tuple[float, ...] | None,
                   all_bands: tuple[float, ...] | None) -> FloatArray:
    """(…, 3) linear sRGB of values on a fit's channels: colour as is, all bands through colour-science,
    a few bands as grey (their mean), since a handful of bands has no colour."""
    values = np.asarray(values, dtype=np.float64)
    if bands is None:
        return values
    if all_bands is not None and tuple(bands) == tuple(all_bands):
        from brdfdb.spectral import spectral_to_rgb_matrix

        return values @ spectral_to_rgb_matrix(tuple(bands))
    grey = values.mean(axis=-1, keepdims=True)
    return np.repeat(grey, 3, axis=-1)
