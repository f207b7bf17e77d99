"""Compressed array BLOBs: how the store keeps sample arrays, masks and chains (DESIGN.md, Store).

zlib at level 1: a 1.46-million-direction RGB measurement (about 100 MB of float64) decodes in
about a third of a second, where higher levels cost several times more to write for little gain
on measured (noisy) floats.
"""

from __future__ import annotations

import json
import zlib

import numpy as np

CODEC = "zlib1"
ZLIB_LEVEL = 1


def encode(array: np.ndarray) -> tuple[str, str, str, bytes]:
    """(dtype, shape JSON, codec, blob) for one array, in C order."""
    array = np.ascontiguousarray(array)
    return array.dtype.str, json.dumps(list(array.shape)), CODEC, zlib.compress(array.tobytes(), ZLIB_LEVEL)


def decode(dtype: str, shape: str, codec: str, blob: bytes) -> np.ndarray:
    """Inverse of :func:`encode`; a writable array."""
    if codec != CODEC:
        raise ValueError(f"unknown array codec {codec!r}")
    raw = zlib.decompress(blob)
    return np.frombuffer(bytearray(raw), dtype=np.dtype(dtype)).reshape(json.loads(shape))
