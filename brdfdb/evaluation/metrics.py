"""Error metrics between measured and fitted BRDFs, all of one form.

Every metric is the weighted RMS of *transformed* residuals,

    E = sqrt( sum_{n,c} w_n v_nc (phi(f_fit) - phi(f))^2 / sum_{n,c} w_n v_nc ),

over samples n and channels c, with w_n the sample weight (1 for scattered samples, the
solid-angle weight on regular grids such as MERL's), v_nc the validity mask (masked entries
never enter) and phi the metric's transform:

========  ==========================================  ===============================================
name      phi(f)                                       source
========  ==========================================  ===============================================
l2        f cos(theta_i)                               Ngan, Durand & Matusik, "Experimental analysis
                                                       of BRDF models", EGSR 2005, Sec. 4 (the
                                                       cosine-weighted L2 of the fitted lobe)
log       log(1 + f cos(theta_i))                      Löw, Kronander, Ynnerman & Unger, "BRDF models
                                                       for accurate and efficient rendering of glossy
                                                       surfaces", ACM TOG 31(1) 2012, Sec. 5, eq. E2
cbrt      (f cos(theta_i))^(1/3)                       Forés, Ferwerda & Gu, "Toward a perceptually
                                                       based metric for BRDF modeling", CIC 20, 2012
                                                       (cube root, as in CIE lightness)
rel       f / rms_w(f)                                 plain relative RMS: the RMS error over the RMS
                                                       of the data, sqrt(sum w (f-g)^2 / sum w f^2)
========  ==========================================  ===============================================

``l2`` and ``rel`` are *quadratic*: phi is linear in f, so the linear colour parameters have a
closed-form optimum (:mod:`brdfdb.fit.projection`). ``log`` and ``cbrt`` are not; for them the
projection uses the Gauss-Newton weights (phi'(f) at the data) and the fitter polishes every
parameter under the exact metric afterwards.

Negative data values are real data (RGL's RGB tables go below 0 where a measured spectrum
leaves the sRGB gamut; Mitsuba's ``measured`` plugin returns them as they are). Each metric
decides what it can use (:meth:`Metric.usable`): ``l2`` and ``rel`` are linear in f and use every
valid entry; ``log`` and ``cbrt`` are compressions of a non-negative signal (log(1 + x) is
undefined below x = -1, and a perceptual cube root of a negative reflectance has no meaning),
so they leave negative entries out, and the fit says how many (:mod:`brdfdb.evaluation.data`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from brdfdb.errors import BrdfdbError
from brdfdb.safemath import FloatArray

#: Floor of f cos(theta_i), relative to its weighted RMS, under which phi'(f) of the cube-root
#: metric is evaluated (phi' is infinite at 0, and measured data has exact zeros).
CBRT_FLOOR_REL = 1e-2


@dataclass(frozen=True)
class Scales:
    """Weighted RMS of the data f and of f cos(theta_i) (1 where the data is all zero)."""

    rms_f: float
    rms_fc: float


@dataclass(frozen=True)
class Metric:
    """One error metric: its transform phi, formula and source."""

    name: str
    formula: str
    reference: str
    quadratic: bool
    #: Whether phi needs f >= 0 (negative data entries are then left out of this metric).
    nonnegative: bool = False

    def usable(self, y: FloatArray) -> np.ndarray | None:
        """(N, C) mask of the data entries this metric can use; None: all of them."""
        return (y >= 0.0) if self.nonnegative else None

    def transform(self, f: FloatArray, cos_i: FloatArray, scales: Scales,
                  fc: FloatArray | None = None) -> FloatArray:
        """phi(f) for values (N, C); ``scales`` are the data's weighted RMS values.

        ``fc`` = f cos(theta_i) when the caller has it (several metrics of one f); the result is
        then a new array, never ``fc`` itself.
        """
        if self.name == "rel":
            return f / scales.rms_f
        if fc is None:
            fc = f * cos_i[:, None]
            return self.transform_into(f, fc, scales, out=fc)  # fc is our own: in place
        return self.transform_into(f, fc, scales, out=np.empty_like(fc))

    def transform_into(self, f: FloatArray, fc: FloatArray, scales: Scales, out: FloatArray) -> FloatArray:
        """phi(f) written into ``out`` (may be ``fc`` itself), given fc = f cos(theta_i): the
        per-fit error pass over every sample then allocates nothing per metric."""
        if self.name == "rel":
            return np.divide(f, scales.rms_f, out=out)
        if self.name == "l2":
            if out is not fc:
                np.copyto(out, fc)
            return out
        if self.name == "log":
            np.maximum(fc, 0.0, out=out)
            return np.log1p(out, out=out)
        return np.cbrt(fc, out=out)

    def slope(self, f: FloatArray, cos_i: FloatArray, scales: Scales) -> FloatArray:
        """phi'(f) at the data: the weights under which the linear projection approximates E."""
        c = cos_i[:, None]
        if self.name == "l2":
            return np.broadcast_to(c, f.shape)
        if self.name == "log":
            return c / (1.0 + np.maximum(f * c, 0.0))
        if self.name == "cbrt":
            fc = np.maximum(f * c, CBRT_FLOOR_REL * scales.rms_fc)
            return c / (3.0 * np.cbrt(fc) ** 2)
        return np.full(f.shape, 1.0 / scales.rms_f)


METRICS: dict[str, Metric] = {
    "l2": Metric("l2", "sqrt(sum w ((f - g) cos ti)^2 / sum w)", "Ngan, Durand & Matusik, EGSR 2005", True),
    "log": Metric("log", "sqrt(sum w (log(1 + f cos ti) - log(1 + g cos ti))^2 / sum w)",
                  "Löw, Kronander, Ynnerman & Unger, ACM TOG 31(1) 2012", False, nonnegative=True),
    "cbrt": Metric("cbrt", "sqrt(sum w ((f cos ti)^(1/3) - (g cos ti)^(1/3))^2 / sum w)",
                   "Forés, Ferwerda & Gu, CIC 2012", False, nonnegative=True),
    "rel": Metric("rel", "sqrt(sum w (f - g)^2 / sum w f^2)", "relative RMS error", True),
}

DEFAULT_METRIC = "l2"


def get_metric(name: str) -> Metric:
    """The metric called ``name``, or a one-line error listing the known ones."""
    if name not in METRICS:
        raise BrdfdbError(f"unknown metric {name!r}; known metrics: {', '.join(METRICS)}")
    return METRICS[name]


def data_scale(y: FloatArray, w_valid: FloatArray) -> float:
    """Weighted RMS of the data (N, C) under weights (N, C); 1 if the data is all zero."""
    total = float(np.sum(w_valid))
    rms = float(np.sqrt(np.sum(w_valid * y * y) / total)) if total > 0 else 0.0
    return rms if rms > 0 and np.isfinite(rms) else 1.0


def metric_error(metric: Metric, f_fit: FloatArray, y: FloatArray, cos_i: FloatArray,
                 w_valid: FloatArray, scales: Scales) -> float:
    """E under ``metric`` for fitted values ``f_fit`` against data ``y`` (both (N, C)).

    ``w_valid`` is w_n v_nc (N, C): a masked entry has weight 0 and never counts, nor does an
    entry the metric cannot use (:meth:`Metric.usable`).
    """
    ok = metric.usable(y)
    if ok is not None:
        w_valid = w_valid * ok
    r = metric.transform(f_fit, cos_i, scales) - metric.transform(y, cos_i, scales)
    total = float(np.sum(w_valid))
    e2 = float(np.sum(w_valid * r * r)) / total if total > 0 else 0.0
    return float(np.sqrt(e2)) if np.isfinite(e2) else float("inf")
