"""MERL ``.binary`` isotropic BRDF files (reader and writer).

Format: Matusik, Pfister, Brand and McMillan, "A Data-Driven Reflectance Model", SIGGRAPH 2003,
as read by MERL's ``BRDFRead.cpp``: three little-endian int32 dimensions (90, 90, 180) =
(theta_h, theta_d, phi_d) bins, then three float64 blocks R, G, B of 90*90*180 values each, in
the flat order of :mod:`brdfdb.grids` (``phi_d + 180 * (theta_d + 90 * theta_h)``). Values are
stored scaled: BRDF = raw * (1/1500, 1.15/1500, 1.66/1500) for R, G, B (``RED_SCALE``...
in ``BRDFRead.cpp``). Negative raw entries mark bins without data (invalid, masked).

Exactness. Reading computes ``raw * scale`` exactly as ``BRDFRead.cpp`` does, and writing
``value / scale``; for every value a MERL file can produce, ``(raw * s) / s * s == raw * s``,
so write->read reproduces values and masks bit for bit, and a file written by :func:`write`
reads and writes back to the same bytes. Multiplication by a constant that is not a power of two
is not one-to-one on float64, so for an arbitrary foreign file some raw entries can come back one
unit in the last place off (the BRDF values stay identical), and invalid entries are written as
-1 whatever negative number the file held.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

from brdfdb.errors import BrdfdbError, FormatError
from brdfdb.geometry import above_horizon, directions_to_angles
from brdfdb.grids import MERL_SHAPE, MERL_SIZE, merl_directions, merl_index, merl_solid_angle_weights
from brdfdb.io.common import MASKED_COUNT_KEY, check_options, masked_values
from brdfdb.io.limits import check_max_samples, check_samples
from brdfdb.measurement import Channels, Measurement, SourceInfo
from brdfdb.safemath import FloatArray

FORMAT = "merl"
EXTENSIONS = (".binary",)

#: BRDFRead.cpp: RED_SCALE (1.0/1500.0), GREEN_SCALE (1.15/1500.0), BLUE_SCALE (1.66/1500.0).
SCALES = np.array([1.0 / 1500.0, 1.15 / 1500.0, 1.66 / 1500.0])

HEADER_BYTES = 12  # three int32 dimensions
_DIMS_BYTES = np.array(MERL_SHAPE, dtype="<i4").tobytes()

#: Raw value written for bins without data (negative = invalid in every MERL reader).
INVALID_RAW = -1.0


@lru_cache(maxsize=1)
def _grid_angles() -> FloatArray:
    """[theta_i, phi_i, theta_o, phi_o] of every MERL bin centre (cached: ~1 s to compute)."""
    return directions_to_angles(*merl_directions())


@lru_cache(maxsize=1)
def _grid_weights() -> FloatArray:
    return merl_solid_angle_weights()


@lru_cache(maxsize=1)
def _grid_above_horizon() -> np.ndarray:
    """Bins whose centre has both directions above the surface (the shared horizon mask).

    Half/difference bins with theta_h + theta_d beyond 90 degrees put a direction below the
    horizon: no BRDF is defined there, so those bins are invalid whatever the file holds.
    """
    return above_horizon(*merl_directions())


def sniff(head: bytes) -> bool:
    """A MERL file starts with the int32 dimensions 90, 90, 180."""
    return head[:HEADER_BYTES] == _DIMS_BYTES


def check_head(head: bytes, size: int, source: str) -> None:
    """Dimensions against the file's ``size`` (before the file is read), then the grid."""
    if size < HEADER_BYTES or len(head) < HEADER_BYTES:
        raise FormatError(source, f"byte {size}", f"file ends after {size} bytes; a MERL "
                          "file starts with three int32 dimensions (12 bytes)")
    dims = [int(d) for d in np.frombuffer(head, dtype="<i4", count=3)]
    if min(dims) <= 0:
        raise FormatError(source, "byte 0", f"dimensions {tuple(dims)} must be positive (expected 90 90 180)")
    n = dims[0] * dims[1] * dims[2]  # Python int: no overflow
    expected = HEADER_BYTES + 3 * 8 * n
    if expected > size:
        what = "truncated" if tuple(dims) == MERL_SHAPE else f"dimensions {tuple(dims)} (byte 0) claim"
        block = "RGB"[min(2, (size - HEADER_BYTES) // (8 * n))]
        raise FormatError(source, f"byte {size}", f"{what}: {expected:,} bytes needed for 3 x "
                          f"{n:,} float64 values, the file has {size:,} (ends in the {block} block)")
    if expected < size:
        raise FormatError(source, f"byte {expected}", f"{size - expected:,} unexpected bytes after "
                          f"the B block (dimensions {tuple(dims)} give {expected:,} bytes)")
    if tuple(dims) != MERL_SHAPE:
        raise FormatError(source, "byte 0", f"dimensions {tuple(dims)}: only the MERL grid (90, 90, 180) "
                          "of theta_h, theta_d, phi_d bins is supported (Matusik et al. 2003)")


def read(data: bytes, source: str, **options: object) -> Measurement:
    """Parse a MERL ``.binary`` file (see the module docstring); option ``max_samples``."""
    check_options(options, {"max_samples"}, source)
    check_head(data[:HEADER_BYTES], len(data), source)
    check_samples(MERL_SIZE, 3, check_max_samples(options.get("max_samples"), source), source, None,
                  "the MERL grid")
    raw = np.frombuffer(data, dtype="<f8", count=3 * MERL_SIZE, offset=HEADER_BYTES)
    scaled = raw.reshape(3, MERL_SIZE).T * SCALES  # negatives stay negative -> masked
    values, valid, n_masked = masked_values(scaled)
    below = ~_grid_above_horizon()
    valid[below] = False
    values[below] = 0.0
    n_masked = int(valid.size - np.count_nonzero(valid))
    return Measurement(
        name=Path(source).stem, angles=_grid_angles().copy(), values=values, valid=valid,
        channels=Channels.rgb(), source=SourceInfo(file_name=Path(source).name, format=FORMAT),
        metadata={MASKED_COUNT_KEY: str(n_masked), "merl.dims": "90 90 180",
                  "merl.bins_below_horizon": str(int(below.sum()))},
        grid="merl", weights=_grid_weights().copy(), isotropic=True, isotropy_basis="format",
    )


def resample_to_merl(m: Measurement) -> tuple[FloatArray, np.ndarray]:
    """(values, valid), each (MERL_SIZE, C): the mean of the valid samples falling in each bin.

    Bins are found with :func:`brdfdb.grids.merl_index` (nearest lower bin, reciprocity folds
    phi_d into [0, pi), phi_h is ignored: anisotropic data is averaged over it). A bin that no
    valid sample reaches is invalid.
    """
    idx = merl_index(*m.directions())
    c = len(m.channels)
    values = np.zeros((MERL_SIZE, c))
    valid = np.zeros((MERL_SIZE, c), dtype=bool)
    for k in range(c):  # a handful of channels; each bincount is vectorised
        w = m.valid[:, k].astype(np.float64)
        sums = np.bincount(idx, weights=m.values[:, k] * w, minlength=MERL_SIZE)
        counts = np.bincount(idx, weights=w, minlength=MERL_SIZE)
        valid[:, k] = counts > 0
        values[:, k] = np.divide(sums, counts, out=np.zeros(MERL_SIZE), where=counts > 0)
    return values, valid


def write(m: Measurement) -> bytes:
    """MERL ``.binary`` bytes of an RGB measurement.

    A measurement on the merl grid is written as it is; any other is resampled first
    (:func:`resample_to_merl`). Invalid bins are written as -1.
    """
    if m.channels.kind != "rgb":
        raise BrdfdbError(f"{m.name}: MERL files hold linear RGB, this measurement has "
                          f"{m.channels.describe()}; convert it to RGB first")
    if m.grid == "merl" and m.n_samples == MERL_SIZE:
        values, valid = m.values, m.valid
    else:
        values, valid = resample_to_merl(m)
    raw = np.where(valid, values / SCALES, INVALID_RAW)
    return _DIMS_BYTES + np.ascontiguousarray(raw.T, dtype="<f8").tobytes()
