"""Which stored fit an export starts from, and the closed-form Lambertian every export can fall back on."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from brdfdb.errors import BrdfdbError
from brdfdb.evaluation.metrics import DEFAULT_METRIC
from brdfdb.export.facts import fact, lambert_model, model_of
from brdfdb.records import FitRecord

if TYPE_CHECKING:
    from brdfdb.export.samples import Samples


#: The note of the Lambertian the exporter solves itself (:func:`diffuse_fit`): no stored fit.
SOLVED_NOTE = "solved in closed form by the exporter"


def choose_fit(records: Sequence[FitRecord], name: str, model: str | None) -> FitRecord:
    """The fit to export: of ``model`` (an alias, key or model name, as ``fit --models`` takes),
    else the first by :func:`brdfdb.evaluation.select.rank` (the default metric) among the fits an RGB
    target can take (colour fits), so that errors are only compared between fits on the same
    channels."""
    from brdfdb.evaluation.select import rank

    typed = list(records)
    if not typed:
        raise BrdfdbError(f"{name!r} has no fits; run 'brdfdb fit {name} --models MODEL' first")
    if model is not None:
        hits = _fits_of(typed, model)
        if not hits:
            import difflib

            have = sorted({r.model for r in typed})
            close = difflib.get_close_matches(model, have, n=3, cutoff=0.3)
            hint = f" (closest: {', '.join(close)})" if close else ""
            raise BrdfdbError(f"{name!r} has no fit of model {model!r}{_resolved(model)}{hint}; "
                              f"its fits: {', '.join(have)}")
        typed = hits
    usable = [r for r in typed if _exportable(r)]
    if not usable:
        fit_channels(typed[0], name)  # raises the reason (spectral bands or channel count)
    ranked = rank(usable, DEFAULT_METRIC)
    return ranked[0] if ranked else usable[0]


def _resolved(model: str) -> str:
    """`` (key)`` when the registry resolves an alias to another key, else empty."""
    from brdfdb.models import resolve_models

    try:
        keys = resolve_models(model)
    except BrdfdbError:
        return ""
    return f" ({', '.join(keys)})" if keys != [model.strip()] else ""


def _fits_of(records: list[FitRecord], model: str) -> list[FitRecord]:
    """Records of a model given as a module name (every variant) or anything the registry's
    resolver takes (:func:`brdfdb.models.resolve_models`: aliases and keys)."""
    from brdfdb.models import resolve_models

    by_name = [r for r in records if model.strip() == fact(model_of(r.model), "name")]
    if by_name:
        return by_name
    try:
        keys = set(resolve_models(model))
    except BrdfdbError:
        keys = {model.strip()}
    return [r for r in records if r.model in keys]


def _exportable(record: FitRecord) -> bool:
    """A colour fit (no spectral bands) with 1 or 3 channels: what RGB renderers take."""
    try:
        fit_channels(record, "")
    except BrdfdbError:
        return False
    return True


def fit_channels(record: FitRecord, name: str) -> int:
    """Channel count of a colour fit; a fit on spectral bands cannot be exported to RGB renderers."""
    if record.bands:
        raise BrdfdbError(f"{name!r}: the {record.model} fit is on spectral bands {list(record.bands)}; "
                          "exports need a colour fit (fit without --bands)")
    kd = record.params.get("kd", record.params.get("ks", [0.0]))
    count = len(kd) if isinstance(kd, list) else 1
    if count not in (1, 3):
        raise BrdfdbError(f"{name!r}: the {record.model} fit has {count} channels; exports need RGB")
    return count


def diffuse_fit(samples: Samples) -> FitRecord:
    """A Lambertian record solved in closed form under the (quadratic) default metric.

    For E = sqrt(sum w v (kd/pi - y)^2 cos^2 / sum w v): kd = pi sum w v cos^2 y / sum w v cos^2,
    clipped to [0, 1].
    """
    d = samples.data
    c2 = d.w_valid * d.cos_i[:, None] ** 2
    kd = np.pi * np.sum(c2 * d.y, axis=0) / np.maximum(np.sum(c2, axis=0), 1e-300)
    kd = np.clip(kd, 0.0, 1.0)
    return FitRecord(model=lambert_model().key, metric=DEFAULT_METRIC, params={"kd": [float(v) for v in kd]},
                     max_theta_deg=d.max_theta_deg, extra={"note": SOLVED_NOTE})


def is_solved(record: FitRecord) -> bool:
    """Whether ``record`` is the exporter's own closed-form Lambertian, not a stored fit."""
    return record.id is None and record.extra.get("note") == SOLVED_NOTE
