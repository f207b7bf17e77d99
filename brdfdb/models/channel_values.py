"""Parameter values as the evaluation code reads them: one value per channel, or one shared value.

Per-channel (colour) parameters take one value or one per channel, a length-1 value broadcasting
over the channels; shared (shape) parameters take exactly one value (DESIGN.md, Channels).
"""

from __future__ import annotations

import numpy as np

from brdfdb.errors import BrdfdbError
from brdfdb.models.base import ParamValues
from brdfdb.safemath import FloatArray


def per_channel(params: ParamValues, name: str) -> FloatArray:
    """A per-channel parameter as a 1-d float array (length 1 broadcasts)."""
    return np.atleast_1d(np.asarray(params[name], dtype=np.float64)).reshape(-1)


def shared(params: ParamValues, name: str) -> float:
    """A shared (not per-channel) parameter as one float."""
    value = np.asarray(params[name], dtype=np.float64)
    if value.size != 1:
        raise BrdfdbError(f"parameter {name!r} is shared across channels; give one value, got {value.size}")
    return float(value.reshape(-1)[0])
