"""The sha256 a measurement is identified by, derived by the store itself (never trusted as given).

With the source file's bytes (every reader keeps them) it is the sha256 of those bytes; a stated
one that differs is refused. A measurement made in code has no file: its sha256 is that of its
samples and channels (the arrays' dtype, shape and bytes, and the channel description), so that
the same samples made twice are one measurement, as the same file read twice is. A measurement
loaded from a store carries the sha256 of its file there but not the bytes (a store loads them
only on request): without bytes, a stated sha256 is kept, as the identity of that file.
"""

from __future__ import annotations

import dataclasses
import hashlib

import numpy as np

from brdfdb.errors import StoreError
from brdfdb.measurement import Measurement

#: The arrays a measurement made in code is identified by, in this order.
SAMPLE_ARRAYS = ("angles", "values", "valid", "weights")


def sample_sha256(m: Measurement) -> str:
    """sha256 of the samples and channels of ``m`` (a measurement with no source bytes)."""
    h = hashlib.sha256(b"brdfdb samples v1\0")
    h.update(repr((m.channels.kind, tuple(m.channels.names), m.channels.rgb_space,
                   m.channels.wavelengths_nm, m.grid)).encode())
    for name in SAMPLE_ARRAYS:
        value = getattr(m, name)
        if value is None:
            h.update(f"\0{name} none".encode())
            continue
        a = np.ascontiguousarray(value)
        h.update(f"\0{name} {a.dtype.str} {a.shape}\0".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def identified(m: Measurement) -> Measurement:
    """``m`` with the sha256 the store derives for it; a stated one that differs is refused."""
    data = m.source.data
    stated = m.source.sha256
    if data is None and stated:
        return m  # loaded from a store: the sha256 of the file it was read from there
    derived = hashlib.sha256(data).hexdigest() if data is not None else sample_sha256(m)
    if stated and stated != derived:
        raise StoreError(f"{m.source.file_name or m.name}: the stated sha256 {stated[:16]}... is not the "
                         "sha256 of its bytes; nothing was stored")
    if stated == derived:
        return m
    return dataclasses.replace(m, source=dataclasses.replace(m.source, sha256=derived))
