"""What every reader shares, whatever its format: its options checked, and invalid values masked
with their count recorded in the metadata."""

from __future__ import annotations

import numpy as np

from brdfdb.errors import BrdfdbError
from brdfdb.measurement import mask_invalid
from brdfdb.safemath import FloatArray

#: Longest piece of file text (a value, a name) quoted in a message.
QUOTE_CHARS = 40

#: Metadata key for the number of masked (sample, channel) entries.
MASKED_COUNT_KEY = "brdfdb.masked_count"


def check_options(options: dict, allowed: set[str], source: str) -> None:
    """Refuse reader options that this reader does not know (a typo would be silently ignored)."""
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise BrdfdbError(f"{source}: unknown reader option(s) {', '.join(unknown)}; "
                          f"known: {', '.join(sorted(allowed)) or 'none'}")


def masked_values(raw: FloatArray) -> tuple[FloatArray, np.ndarray, int]:
    """(clean values, valid mask, number masked) via measurement.mask_invalid."""
    values, valid = mask_invalid(raw)
    return values, valid, int(valid.size - np.count_nonzero(valid))


def mask_in_place(raw: FloatArray) -> tuple[FloatArray, np.ndarray, int]:
    """:func:`masked_values` without a second copy of the values: (raw cleaned, valid, masked).

    Same rule as :func:`brdfdb.measurement.mask_invalid`: NaN, infinite and negative values are
    invalid and become 0.
    """
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(raw) & (raw >= 0.0)
    raw[~valid] = 0.0
    return raw, valid, int(valid.size - np.count_nonzero(valid))
