"""Compressed array BLOBs: how the store keeps sample arrays, masks and chains (DESIGN.md, Store).

zlib at level 1, kept only where it pays: noisy measured floats shrink by a few percent at
most, and inflating them costs more than reading the bytes, so an array whose compressed form
is not at least ``MIN_SAVING`` smaller is stored raw. Masks, weights and regular grids compress
well. A 1.46-million-direction RGB measurement reads back in about a quarter of a second.
"""

from __future__ import annotations

import json
import zlib

import numpy as np

ZLIB = "zlib1"
RAW = "raw"
ZLIB_LEVEL = 1
#: Fraction of the raw size that compression must save to be used.
MIN_SAVING = 0.2


def pack(raw: bytes) -> tuple[str, bytes]:
    """(codec, blob): zlib where it saves at least MIN_SAVING, else the bytes as they are."""
    packed = zlib.compress(raw, ZLIB_LEVEL)
    return (ZLIB, packed) if len(packed) <= (1 - MIN_SAVING) * len(raw) else (RAW, raw)


def unpack(codec: str, blob: bytes) -> bytes:
    """Inverse of :func:`pack`."""
    if codec not in (ZLIB, RAW):
        raise ValueError(f"unknown codec {codec!r}")
    return zlib.decompress(blob) if codec == ZLIB else blob


def encode(array: np.ndarray) -> tuple[str, str, str, bytes]:
    """(dtype, shape JSON, codec, blob) for one array, in C order."""
    array = np.ascontiguousarray(array)
    codec, blob = pack(array.tobytes())
    return array.dtype.str, json.dumps(list(array.shape)), codec, blob


def decode(dtype: str, shape: str, codec: str, blob: bytes) -> np.ndarray:
    """Inverse of :func:`encode`; a writable array."""
    raw = unpack(codec, blob)
    return np.frombuffer(bytearray(raw), dtype=np.dtype(dtype)).reshape(json.loads(shape))
