"""Compressed array BLOBs: how the store keeps sample arrays, masks and chains (DESIGN.md, Store).

zlib at level 1, kept only where it pays: noisy measured floats shrink by a few percent at
most, and inflating them costs more than reading the bytes, so an array whose compressed form
is not at least ``MIN_SAVING`` smaller is stored raw. Masks, weights and regular grids compress
well. A 1.46-million-direction RGB measurement reads back in about a quarter of a second.

Each array row carries a checksum (:func:`checksum`: sha256 of its dtype, shape, codec and
stored bytes), checked before any array is returned, so that damaged bytes never become numbers
that look right (SQLite's own ``integrity_check`` does not read BLOB contents). Large blobs are
hashed on a second thread while they inflate (hashlib and zlib both release the GIL); inflation
is bounded by the size the row states, so a damaged stream cannot exhaust memory meanwhile.
"""

from __future__ import annotations

import hashlib
import json
import threading
import zlib

import numpy as np

ZLIB = "zlib1"
RAW = "raw"
ZLIB_LEVEL = 1
#: Fraction of the raw size that compression must save to be used.
MIN_SAVING = 0.2
#: Blobs from this size on are checked on a second thread while they decode.
PARALLEL_CHECK_BYTES = 1 << 20


class DamagedArrayError(ValueError):
    """Stored array bytes that fail their checksum or do not decode (the message says how)."""


def pack(raw: bytes) -> tuple[str, bytes]:
    """(codec, blob): zlib where it saves at least MIN_SAVING, else the bytes as they are."""
    packed = zlib.compress(raw, ZLIB_LEVEL)
    return (ZLIB, packed) if len(packed) <= (1 - MIN_SAVING) * len(raw) else (RAW, raw)


def unpack(codec: str, blob: bytes, size: int | None = None) -> bytes:
    """Inverse of :func:`pack`; ``size``, when known, is the length the result must have.

    Damaged bytes raise :class:`DamagedArrayError`, never zlib's own error; with ``size`` a stream
    that would inflate beyond it is stopped there (a damaged length cannot exhaust memory).
    """
    if codec not in (ZLIB, RAW):
        raise DamagedArrayError(f"unknown codec {printable_short(codec)}")
    if codec == RAW:
        raw = bytes(blob)
    else:
        try:
            inflater = zlib.decompressobj()
            raw = inflater.decompress(blob, size + 1) if size is not None else inflater.decompress(blob)
            if not inflater.eof and (size is None or len(raw) <= size):
                raise DamagedArrayError("its compressed stream is cut short")
        except zlib.error as exc:
            raise DamagedArrayError(f"its compressed stream does not inflate ({exc})") from None
    if size is not None and len(raw) != size:
        raise DamagedArrayError(f"it holds {len(raw):,} bytes, not the {size:,} its header states")
    return raw


def checksum(dtype: str, shape: str, codec: str, blob: bytes) -> str:
    """sha256 of an array row as stored: its description and its (compressed) bytes."""
    h = hashlib.sha256()
    for part in (dtype, shape, codec):
        h.update(str(part).encode("utf-8", "surrogatepass") + b"\0")
    h.update(blob)
    return h.hexdigest()


def encode(array: np.ndarray) -> tuple[str, str, str, bytes, str]:
    """(dtype, shape JSON, codec, blob, checksum) for one array, in C order."""
    array = np.ascontiguousarray(array)
    codec, blob = pack(array.tobytes())
    dtype, shape = array.dtype.str, json.dumps(list(array.shape))
    return dtype, shape, codec, blob, checksum(dtype, shape, codec, blob)


def decode(dtype: str, shape: str, codec: str, blob: bytes, sha256: str | None = None) -> np.ndarray:
    """Inverse of :func:`encode`; a writable array. ``sha256`` None: a row from before checksums.

    Raises :class:`DamagedArrayError` for bytes that fail the checksum (said first, whatever else
    is wrong) or do not make the array their description states.
    """
    check = None
    if sha256 is not None:
        if len(blob) >= PARALLEL_CHECK_BYTES:
            check = _Checksum(dtype, shape, codec, blob)
            check.start()
        elif checksum(dtype, shape, codec, blob) != sha256:
            raise DamagedArrayError("its bytes do not match their checksum")
    try:
        array = _decode_unchecked(dtype, shape, codec, blob)
    except DamagedArrayError:
        _require_match(check, sha256)
        raise
    _require_match(check, sha256)
    return array


class _Checksum(threading.Thread):
    """:func:`checksum` of one row, computed beside the decoding."""

    def __init__(self, *row: object) -> None:
        super().__init__(daemon=True)
        self.row, self.digest = row, ""

    def run(self) -> None:
        self.digest = checksum(*self.row)


def _require_match(check: _Checksum | None, sha256: str | None) -> None:
    if check is not None:
        check.join()
        if check.digest != sha256:
            raise DamagedArrayError("its bytes do not match their checksum")


def _decode_unchecked(dtype: str, shape: str, codec: str, blob: bytes) -> np.ndarray:
    try:
        dt = np.dtype(dtype)
        if dt.hasobject:
            raise ValueError(dtype)
        dims = json.loads(shape)
        if not isinstance(dims, list) or not all(isinstance(d, int) and d >= 0 for d in dims):
            raise ValueError(shape)
        size = int(np.prod(dims, dtype=np.int64)) * dt.itemsize
    except (TypeError, ValueError):
        raise DamagedArrayError(f"its description is unreadable (dtype {printable_short(dtype)}, "
                           f"shape {printable_short(shape)})") from None
    raw = unpack(codec, blob, size)
    return np.frombuffer(bytearray(raw), dtype=dt).reshape(dims)


def printable_short(text: object, limit: int = 40) -> str:
    """A stored text for an error line: its repr, cut to ``limit`` characters."""
    shown = repr(text)
    return shown if len(shown) <= limit else shown[: limit - 3] + "..."
