"""brdfdb.store.arrays: what goes into a BLOB comes back bit for bit, and damage is never decoded.

References: numpy's own byte representation (``tobytes``) and hashlib's sha256 of the row as
the module documents it; the damaged cases are built by flipping stored bytes.
"""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from brdfdb.store import arrays

rng = np.random.default_rng(7)

CASES = {
    "noisy floats (stored raw)": rng.normal(size=(1000, 3)),
    "a mask (compressed)": rng.random((5000, 3)) > 0.1,
    "a regular grid (compressed)": np.tile(np.linspace(0.0, 1.0, 90), (200, 1)),
    "empty": np.zeros((0, 3)),
    "large, checked beside decoding": rng.normal(size=(arrays.PARALLEL_CHECK_BYTES // 8 + 1000,)),
}


@pytest.mark.parametrize("name", list(CASES))
def test_round_trip_is_exact(name: str) -> None:
    a = CASES[name]
    dtype, shape, codec, blob, sha = arrays.encode(a)
    back = arrays.decode(dtype, shape, codec, blob, sha)
    assert back.dtype == a.dtype and back.shape == a.shape and back.tobytes() == a.tobytes()
    back[...] = 0  # writable, and not a view of the stored bytes
    assert arrays.decode(dtype, shape, codec, blob, sha).tobytes() == a.tobytes()


def test_compression_is_used_only_where_it_pays() -> None:
    assert arrays.encode(CASES["noisy floats (stored raw)"])[2] == arrays.RAW
    assert arrays.encode(CASES["a mask (compressed)"])[2] == arrays.ZLIB


def test_checksum_is_sha256_of_description_and_bytes() -> None:
    dtype, shape, codec, blob, sha = arrays.encode(CASES["a mask (compressed)"])
    h = hashlib.sha256()
    for part in (dtype, shape, codec):
        h.update(part.encode() + b"\0")
    h.update(blob)
    assert sha == h.hexdigest()


@pytest.mark.parametrize("name", ["noisy floats (stored raw)", "a mask (compressed)",
                                  "large, checked beside decoding"])
def test_a_flipped_byte_fails_the_checksum(name: str) -> None:
    dtype, shape, codec, blob, sha = arrays.encode(CASES[name])
    damaged = bytearray(blob)
    damaged[len(damaged) // 2] ^= 0x01
    with pytest.raises(arrays.DamagedArrayError, match="checksum"):
        arrays.decode(dtype, shape, codec, bytes(damaged), sha)


def test_a_truncated_blob_names_the_checksum_first() -> None:
    """A cut stream is also undecodable; the checksum is what the error states (said first)."""
    dtype, shape, codec, blob, sha = arrays.encode(CASES["large, checked beside decoding"])
    with pytest.raises(arrays.DamagedArrayError, match="checksum"):
        arrays.decode(dtype, shape, codec, blob[:-100], sha)


def test_rows_without_checksums_still_refuse_what_does_not_decode() -> None:
    """Rows from before checksums (sha256 None): a stream that inflates beyond its stated size,
    a cut one, an unknown codec and an unreadable description are each one DamagedArrayError."""
    dtype, shape, codec, blob, _ = arrays.encode(CASES["a mask (compressed)"])
    with pytest.raises(arrays.DamagedArrayError, match=r"cut short|inflate"):
        arrays.decode(dtype, shape, codec, blob[: len(blob) // 2])
    with pytest.raises(arrays.DamagedArrayError, match="not the"):
        arrays.decode(dtype, "[10, 3]", codec, blob)
    with pytest.raises(arrays.DamagedArrayError, match="unknown codec"):
        arrays.decode(dtype, shape, "lzma", blob)
    with pytest.raises(arrays.DamagedArrayError, match="description"):
        arrays.decode("|O", shape, codec, blob)
