"""Writing stored measurements in other formats (``brdfdb convert``)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from brdfdb.errors import BrdfdbError
from brdfdb.measurement import Measurement
from brdfdb.spectral import to_rgb

#: Below this share of the MERL bins above the horizon holding data, convert warns on stderr:
#: a MERL file is a dense table, and a reader sees "no data" (-1) in every other bin.
SPARSE_MERL_COVERAGE = 0.10
#: The formats a stored measurement can be written in.
TARGETS = ("merl", "csv")


@dataclass(frozen=True)
class Conversion:
    """The bytes to write, notes on what the conversion did, and warnings the user must see."""

    data: bytes
    notes: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)


def convert_measurement(m: Measurement, target: str, *, illuminant: str = "D65", space: str = "sRGB",
                        original: bytes | None = None) -> Conversion:
    """The file for target ``merl`` or ``csv``, with what the conversion did.

    A measurement written to the format it was read from is its ``original`` source bytes, when
    the store has them: exact, where re-encoding could not be (MERL's channel scale factors are
    not invertible in float64).
    """
    if original is not None and target == m.source.format:
        return Conversion(original, ["the original file, unchanged"])
    if target == "merl":
        return _to_merl(m, illuminant, space)
    if target == "csv":
        from brdfdb.io import gonio_csv

        return Conversion(gonio_csv.write(m))
    raise BrdfdbError(f"unknown conversion target {target!r}; choose one of {', '.join(TARGETS)}")


def _to_merl(m: Measurement, illuminant: str, space: str) -> Conversion:
    from brdfdb.grids import MERL_SIZE
    from brdfdb.io import merl

    notes = []
    if m.channels.kind == "spectral":
        m = to_rgb(m, illuminant, space)
        notes.append(f"spectral converted to linear {space} under {illuminant}")
    elif m.channels.kind != "rgb":
        raise BrdfdbError(f"{m.name}: MERL holds RGB; channels {m.channels.describe()} cannot be written")
    warnings = [] if m.isotropic else [
        f"{m.name}: an anisotropic measurement written to MERL, an isotropic "
        "table (theta_h, theta_d, phi_d: no azimuth of the half vector): each bin is the mean over the "
        "tangent's azimuth, so the anisotropy is averaged away. Convert --to csv to keep it"]
    if m.grid != "merl" or m.n_samples != MERL_SIZE:
        values, valid = merl.resample_to_merl(m)
        notes.append(f"{m.n_samples:,} samples resampled onto the MERL grid "
                     "(each bin the mean of the samples in it)")
        m = replace(m, angles=merl._grid_angles(), values=values, valid=valid, grid="merl", weights=None)
    above = merl._grid_above_horizon()  # the bins where a BRDF is defined
    filled, defined = int(np.count_nonzero(m.valid.any(axis=1) & above)), int(above.sum())
    share = filled / defined
    notes.append(f"data in {filled:,} of the {defined:,} bins above the horizon ({_percent(share)}); "
                 "the other bins are masked (written as -1, no data)")
    if share < SPARSE_MERL_COVERAGE:
        warnings.append(f"{m.name}: the MERL file has data in only {_percent(share)} of its bins above the "
                        "horizon; a tool reading it finds no reflectance anywhere else. Convert --to csv to "
                        "keep the samples as measured, or fit a model and export that instead")
    return Conversion(merl.write(m), notes, warnings)


def _percent(share: float) -> str:
    """A share as a percentage that never rounds a small non-zero share to 0 or a near-total to 100."""
    pct = 100.0 * share
    if 0.0 < pct < 1.0:
        return f"{pct:.2g}%"
    if 99.0 < pct < 100.0:
        return f"{min(pct, 99.99):.2f}%"
    return f"{pct:.1f}%"
