"""UTIA anisotropic BRDF files (reader and writer), raw doubles (``.bin``) or OpenEXR (``.exr``).

Format: the UTIA BRDF database of Filip & Vavra, "Template-Based Sampling of Anisotropic BRDFs",
Computer Graphics Forum 33(7) (Pacific Graphics 2014): 150 materials, each measured at
theta_i, theta_o = 0, 15, ..., 75 deg (6) and phi_i, phi_o = 0, 7.5, ..., 352.5 deg (48), both
directions, RGB. The layout is that of the database's published loader (Jiri Filip's
``TBRDF.cpp``, as adapted in ALTA's ``data_utia`` plugin by L. Belcour, 2015, and in A.
Sztrajman's ``read_brdf.py`` "based on the code by Jiri Filip"), whose look-up reads value
``Bd[plane * nr * nc + nc * (npi * iti + ipi) + npv * itv + ipv]`` with nr = npi * nti and
nc = npv * ntv, i.e. a 288 x 288 image per channel:

- row ``48 * iti + ipi`` is the incidence (theta_i = 15 iti, phi_i = 7.5 ipi degrees),
- column ``48 * itv + ipv`` the outgoing direction (theta_o = 15 itv, phi_o = 7.5 ipv degrees);
- raw form: the R, G and B planes one after another, 3 x 288 x 288 float64, little-endian
  (written from x86 memory; read there with ``fread``/``np.fromfile``), 1,990,656 bytes, no header;
- EXR form: one 288 x 288 RGB image, pixel (row, column) as above (ALTA's ``indexEXR = i*W+j``).

Values are BRDF in sr^-1, linear RGB (Rec.709/sRGB primaries), as those loaders use them (no
transfer curve, no cosine factor). Negative values (calibration noise below 0) are kept out of
fits as invalid; NaN or infinite values mean a damaged file and are refused with their place.
Both directions point away from the surface (DESIGN.md frame), phi measured from the sample's
reference direction, taken as its tangent (``tangent_phi`` 0). The data is anisotropic by
format. Samples are the 82,944 grid pairs as stored (at theta = 0 the 48 azimuths repeat one
direction), with solid-angle weights of their outgoing cells; the grid and its interpolation
between the nodes are :mod:`brdfdb.tabulated.utia`.

The EXR header is parsed here byte by byte (magic, version flags, the ``channels``,
``compression`` and ``dataWindow`` attributes, the chunk offset table and each chunk's extent)
so that a wrong, truncated or foreign file is refused at its byte; only the checked pixel data
is decoded, by the OpenEXR library.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import struct
import sys
import tempfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from brdfdb.errors import BrdfdbError, FormatError
from brdfdb.geometry import spherical_to_vector
from brdfdb.io.common import QUOTE_CHARS, check_options
from brdfdb.io.limits import check_max_samples, check_samples
from brdfdb.measurement import Channels, Measurement, SourceInfo
from brdfdb.safemath import FloatArray
from brdfdb.sanitize import shorten
from brdfdb.tabulated.utia import (
    N_PHI,
    N_SAMPLES,
    SIDE,
    STEP_PHI_DEG,
    STEP_THETA_DEG,
    UTIATable,
    grid_angles,
    grid_weights,
)

FORMAT = "utia"
EXTENSIONS = (".bin", ".exr")
GRID = "utia"

CHANNELS = ("R", "G", "B")
RAW_BYTES = len(CHANNELS) * N_SAMPLES * 8  # 1,990,656

EXR_MAGIC = b"\x76\x2f\x31\x01"
#: EXR version-field flags (OpenEXR file layout: bit 9 tiled, 11 deep data, 12 multi-part).
_EXR_TILED, _EXR_NONIMAGE, _EXR_MULTIPART = 0x200, 0x800, 0x1000
#: Scan lines per chunk by compression code (OpenEXR file layout: NONE, RLE, ZIPS, ZIP, PIZ,
#: PXR24, B44, B44A, DWAA, DWAB).
_LINES_PER_CHUNK = {0: 1, 1: 1, 2: 1, 3: 16, 4: 32, 5: 16, 6: 32, 7: 32, 8: 32, 9: 256}
_PIXEL_TYPES = {0: "uint", 1: "half", 2: "float"}


# ---------------------------------------------------------------------------------------------
# Places in a file, for messages
# ---------------------------------------------------------------------------------------------

def _place(flat: int) -> str:
    """Channel and angles (degrees) of a flat index into the (3, 288, 288) planes."""
    plane, rest = divmod(flat, N_SAMPLES)
    row, col = divmod(rest, SIDE)
    return (f"{CHANNELS[plane]} at theta_i {STEP_THETA_DEG * (row // N_PHI):g}, phi_i "
            f"{STEP_PHI_DEG * (row % N_PHI):g}, theta_o {STEP_THETA_DEG * (col // N_PHI):g}, phi_o "
            f"{STEP_PHI_DEG * (col % N_PHI):g} deg (row {row}, column {col})")


# ---------------------------------------------------------------------------------------------
# Reader contract
# ---------------------------------------------------------------------------------------------

def table(data: bytes, source: str) -> UTIATable:
    """The file's values evaluable at any direction pair (:func:`brdfdb.io.source_table`)."""
    m = read(data, source)
    return UTIATable(m.values, m.valid)


def sniff(head: bytes) -> bool:
    """An OpenEXR file (the raw form has no magic: it is known by its ``.bin`` suffix)."""
    return head[:4] == EXR_MAGIC


def check_head(head: bytes, size: int, source: str) -> None:
    """Refuse from the first bytes and the size: a raw file of the wrong size, an EXR file whose
    header (where the first bytes hold it whole) is not a 288 x 288 RGB scanline image."""
    if head[:4] == EXR_MAGIC:
        with contextlib.suppress(_HeaderPastHeadError):  # longer than the first bytes: read() checks it
            _parse_exr_header(head, source, size)
        return
    _check_raw_size(size, source)


def read(data: bytes, source: str, **options: object) -> Measurement:
    """Parse a UTIA file, raw or EXR (module docstring); option ``max_samples``."""
    check_options(options, {"max_samples"}, source)
    check_samples(N_SAMPLES, len(CHANNELS), check_max_samples(options.get("max_samples"), source), source,
                  None, "the UTIA grid")
    if data[:4] == EXR_MAGIC:
        planes, form = _read_exr(data, source)
    else:
        planes, form = _read_raw(data, source), "raw float64 (little-endian), planes R, G, B"
    _refuse_non_finite(planes, source, form)
    values = planes.reshape(len(CHANNELS), N_SAMPLES).T.astype(np.float64)
    valid = values >= 0.0
    values = np.where(valid, values, 0.0)
    return Measurement(
        name=Path(source).stem, angles=grid_angles(), values=values, valid=valid, channels=Channels.rgb(),
        source=SourceInfo(file_name=Path(source).name, format=FORMAT, angle_unit="degrees",
                          angle_unit_stated=True),
        metadata={"utia.form": form, "utia.grid": "theta 0-75 deg step 15, phi 0-352.5 deg step 7.5, "
                  "both directions (Filip & Vavra 2014)", "utia.negative_values": str(int((~valid).sum())),
                  "rgb_space": "linear sRGB/Rec.709 (as the UTIA loaders read it)"},
        grid=GRID, weights=grid_weights(), isotropic=False, isotropy_basis="format",
    )


def _refuse_non_finite(planes: np.ndarray, source: str, form: str) -> None:
    bad = ~np.isfinite(planes.reshape(-1))
    if bad.any():
        k = int(np.argmax(bad))
        what = "NaN" if np.isnan(planes.reshape(-1)[k]) else "infinite"
        where = f"byte {8 * k}" if form.startswith("raw") else None
        raise FormatError(source, where, f"value {_place(k)} is {what} ({int(bad.sum()):,} non-finite "
                          "values); a BRDF value must be a finite number")


# ---------------------------------------------------------------------------------------------
# Raw doubles
# ---------------------------------------------------------------------------------------------

def _check_raw_size(size: int, source: str) -> None:
    if size < RAW_BYTES:
        plane = CHANNELS[min(size // (8 * N_SAMPLES), 2)]
        raise FormatError(source, f"byte {size}", f"truncated: a UTIA raw file is {RAW_BYTES:,} bytes "
                          f"(3 x 288 x 288 float64), this one ends after {size:,} (in the {plane} plane)")
    if size > RAW_BYTES:
        raise FormatError(source, f"byte {RAW_BYTES}", f"{size - RAW_BYTES:,} unexpected bytes after the B "
                          f"plane: a UTIA raw file is exactly {RAW_BYTES:,} bytes (3 x 288 x 288 float64)")


def _read_raw(data: bytes, source: str) -> np.ndarray:
    _check_raw_size(len(data), source)
    return np.frombuffer(data, dtype="<f8").reshape(len(CHANNELS), SIDE, SIDE)


def write_raw(values: ArrayLike) -> bytes:
    """A raw UTIA file of (82944, 3) values in :func:`grid_angles` order (or (3, 288, 288) planes)."""
    return np.ascontiguousarray(_planes(values), dtype="<f8").tobytes()


def _planes(values: ArrayLike) -> np.ndarray:
    v = np.asarray(values, dtype=np.float64)
    if v.shape == (N_SAMPLES, len(CHANNELS)):
        return v.T.reshape(len(CHANNELS), SIDE, SIDE)
    if v.shape != (len(CHANNELS), SIDE, SIDE):
        raise BrdfdbError(f"UTIA values must be ({N_SAMPLES}, 3) or (3, {SIDE}, {SIDE}), not {v.shape}")
    return v


def tabulate(brdf: Callable[[FloatArray, FloatArray], ArrayLike], form: str = "raw") -> bytes:
    """A UTIA file (``raw`` or ``exr``) of ``brdf(wi, wo) -> (N, 3)`` (sr^-1) on the grid."""
    if form not in ("raw", "exr"):
        raise BrdfdbError(f"unknown UTIA form {form!r}; choose raw or exr")
    angles = grid_angles()
    wi = spherical_to_vector(angles[:, 0], angles[:, 1])
    wo = spherical_to_vector(angles[:, 2], angles[:, 3])
    values = np.asarray(brdf(wi, wo), dtype=np.float64)
    return write_raw(values) if form == "raw" else write_exr(values)


# ---------------------------------------------------------------------------------------------
# OpenEXR
# ---------------------------------------------------------------------------------------------

class _HeaderPastHeadError(Exception):
    """The EXR header runs past the bytes given (only the first bytes were read)."""


@dataclass(frozen=True)
class ExrHeader:
    """What the reader needs of an EXR header, checked: channel name -> pixel type name,
    compression code, and where the chunk offset table starts."""

    channels: dict[str, str]
    compression: int
    table_at: int


class _ExrCursor:
    """Little-endian reads of an EXR header that name the byte where the data runs out."""

    def __init__(self, data: bytes, source: str, size: int) -> None:
        self.data, self.source, self.size, self.pos = data, source, size, 4

    def need(self, n: int, what: str) -> None:
        if self.pos + n > len(self.data):
            if len(self.data) < self.size:
                raise _HeaderPastHeadError
            raise FormatError(self.source, f"byte {self.pos}", f"truncated EXR header while reading {what} "
                              f"({n} bytes needed, {len(self.data) - self.pos} left)")

    def take(self, fmt: str, what: str) -> tuple:
        n = struct.calcsize(fmt)
        self.need(n, what)
        out = struct.unpack_from(fmt, self.data, self.pos)
        self.pos += n
        return out

    def name(self, what: str) -> str:
        """A NUL-terminated name (at most 255 bytes: OpenEXR's long-name limit)."""
        end = self.data.find(b"\x00", self.pos, self.pos + 256)
        if end < 0:
            if self.pos + 256 > len(self.data):
                self.need(len(self.data) - self.pos + 1, what)  # the data ran out first
            raise FormatError(self.source, f"byte {self.pos}",
                              f"{what} has no terminating NUL within 255 bytes")
        raw = self.data[self.pos:end]
        self.pos = end + 1
        return raw.decode("latin-1")


def _parse_exr_header(data: bytes, source: str, size: int) -> ExrHeader:
    """Check the header of an EXR file of ``size`` bytes whose first bytes are ``data``."""
    cur = _ExrCursor(data, source, size)
    (flags,) = cur.take("<I", "the version")
    if flags & 0xFF != 2:
        raise FormatError(source, "byte 4", f"EXR version {flags & 0xFF}; expected 2")
    if flags & (_EXR_TILED | _EXR_NONIMAGE | _EXR_MULTIPART):
        raise FormatError(source, "byte 4", "a tiled, deep or multi-part EXR; UTIA files are single-part "
                          "scanline images")
    attrs: dict[str, tuple[str, int, bytes]] = {}
    while True:
        at = cur.pos
        name = cur.name("an attribute name")
        if not name:
            break
        kind = cur.name(f"the type of attribute {name[:QUOTE_CHARS]!r}")
        (n,) = cur.take("<i", f"the size of attribute {name[:QUOTE_CHARS]!r}")
        if n < 0 or cur.pos + n > size:
            raise FormatError(source, f"byte {cur.pos - 4}", f"truncated or corrupt: attribute "
                              f"{name[:QUOTE_CHARS]!r} claims {n:,} bytes, past the end of the "
                              f"{size:,}-byte file")
        cur.need(n, f"attribute {name[:QUOTE_CHARS]!r}")
        attrs[name] = (kind, at, data[cur.pos:cur.pos + n])
        cur.pos += n
    header = ExrHeader(_channels(attrs, source), _compression(attrs, source), cur.pos)
    _check_window(attrs, source)
    return header


def _attr(attrs: dict[str, tuple[str, int, bytes]], name: str, kind: str, source: str) -> tuple[int, bytes]:
    if name not in attrs:
        raise FormatError(source, None, f"the EXR header has no {name!r} attribute")
    got, at, value = attrs[name]
    if got != kind:
        raise FormatError(source, f"byte {at}", f"EXR attribute {name!r} is of type {got[:QUOTE_CHARS]!r}, "
                          f"expected {kind!r}")
    return at, value


def _channels(attrs: dict[str, tuple[str, int, bytes]], source: str) -> dict[str, str]:
    """The ``channels`` list (name, pixel type, sampling): R, G and B at full resolution."""
    at, value = _attr(attrs, "channels", "chlist", source)
    out, pos = {}, 0
    while pos < len(value) and value[pos] != 0:
        end = value.find(b"\x00", pos)
        if end < 0 or end + 17 > len(value):
            raise FormatError(source, f"byte {at}", "EXR channel list is cut short")
        name = value[pos:end].decode("latin-1")
        ptype, _, xs, ys = struct.unpack_from("<iB3xii", value, end + 1)
        if ptype not in _PIXEL_TYPES or (xs, ys) != (1, 1):
            raise FormatError(source, f"byte {at}", f"EXR channel {name[:QUOTE_CHARS]!r} has pixel type "
                              f"{ptype} and sampling {xs}x{ys}; expected half, float or uint at 1x1")
        out[name] = _PIXEL_TYPES[ptype]
        pos = end + 17
    missing = [c for c in CHANNELS if c not in out]
    if missing:
        raise FormatError(source, f"byte {at}", f"EXR channels {', '.join(map(repr, out)) or 'none'}; "
                          f"a UTIA file has R, G and B (missing {', '.join(missing)})")
    return out


def _compression(attrs: dict[str, tuple[str, int, bytes]], source: str) -> int:
    at, value = _attr(attrs, "compression", "compression", source)
    code = value[0] if value else -1
    if code not in _LINES_PER_CHUNK:
        raise FormatError(source, f"byte {at}", f"unknown EXR compression code {code}")
    return code


def _check_window(attrs: dict[str, tuple[str, int, bytes]], source: str) -> None:
    at, value = _attr(attrs, "dataWindow", "box2i", source)
    if len(value) != 16:
        raise FormatError(source, f"byte {at}", f"EXR dataWindow of {len(value)} bytes; expected 16")
    x0, y0, x1, y1 = struct.unpack("<4i", value)
    w, h = x1 - x0 + 1, y1 - y0 + 1
    if (w, h) != (SIDE, SIDE):
        raise FormatError(source, f"byte {at}", f"EXR image of {w} x {h} pixels; a UTIA file is "
                          f"{SIDE} x {SIDE} (rows: 6 theta_i x 48 phi_i, columns: 6 theta_o x 48 phi_o)")


def _check_chunks(data: bytes, header: ExrHeader, source: str) -> None:
    """Every scanline chunk's offset and extent inside the file (truncation named at its byte)."""
    n_chunks = math.ceil(SIDE / _LINES_PER_CHUNK[header.compression])
    table_end = header.table_at + 8 * n_chunks
    if table_end > len(data):
        raise FormatError(source, f"byte {len(data)}", f"truncated: the EXR chunk offset table needs "
                          f"{table_end:,} bytes, the file has {len(data):,}")
    offsets = np.frombuffer(data, dtype="<u8", count=n_chunks, offset=header.table_at)
    for k, off in enumerate(offsets.tolist()):
        if off < table_end or off + 8 > len(data):
            raise FormatError(source, f"byte {header.table_at + 8 * k}",
                              f"EXR chunk {k} at byte offset {off:,}, outside the {len(data):,}-byte "
                              "file's pixel data (truncated or corrupt)")
        (n,) = struct.unpack_from("<i", data, off + 4)
        if n < 0 or off + 8 + n > len(data):
            raise FormatError(source, f"byte {off + 4}", f"truncated: EXR chunk {k} claims {n:,} bytes from "
                              f"byte {off + 8:,}; the file has {len(data):,}")


def _read_exr(data: bytes, source: str) -> tuple[np.ndarray, str]:
    try:
        header = _parse_exr_header(data, source, len(data))
    except _HeaderPastHeadError:  # cannot happen with the whole file; keeps the contract total
        raise FormatError(source, None, "truncated EXR header") from None
    _check_chunks(data, header, source)
    import OpenEXR

    with _library_output() as said:
        try:
            with OpenEXR.File(io.BytesIO(data), separate_channels=True) as f:
                channels = f.channels()
                planes = np.stack([np.asarray(channels[c].pixels, dtype=np.float64) for c in CHANNELS])
        except Exception as exc:  # the library's own errors (damaged compressed data)
            failure = exc
        else:
            failure = None
    if failure is not None:
        reason = _first_line(said) or _first_line([str(failure)]) or type(failure).__name__
        raise FormatError(source, None, f"EXR pixel data cannot be decoded ({reason})")
    types = "/".join(sorted({header.channels[c] for c in CHANNELS}))
    return planes, f"OpenEXR ({types}, compression code {header.compression}), 288 x 288 RGB"


@contextlib.contextmanager
def _library_output() -> Iterator[list[str]]:
    """Capture what the OpenEXR library prints on file descriptors 1 and 2 (it reports a damaged
    chunk there, then raises a vaguer exception): the CLI's output stays one line, and the
    caller gets the library's own words. The list is filled when the block ends."""
    said: list[str] = []
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    saved = [os.dup(1), os.dup(2)]
    python_side = io.StringIO()  # the binding prints some warnings through sys.stdout
    with tempfile.TemporaryFile() as sink, contextlib.redirect_stdout(python_side), \
            contextlib.redirect_stderr(python_side):
        os.dup2(sink.fileno(), 1)
        os.dup2(sink.fileno(), 2)
        try:
            yield said
        finally:
            _flush_c_stdio()  # what the library printed but C stdio still buffers goes to the sink
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
            sink.seek(0)
            said.extend(sink.read(64 * 1024).decode("utf-8", "replace").splitlines())
            said.extend(python_side.getvalue()[:64 * 1024].splitlines())


def _flush_c_stdio() -> None:
    """fflush(NULL): every C stdio stream (C++ iostreams write through them by default)."""
    import ctypes

    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None).fflush(None)


def _first_line(lines: list[str]) -> str:
    """The first line that says something, without the library's buffer name."""
    for line in lines:
        text = line.replace("<python_buffer>:", "").strip()
        if text and not text.startswith("Warning:"):
            return shorten(text, QUOTE_CHARS * 4)
    return ""


def write_exr(values: ArrayLike, pixel_type: str = "float") -> bytes:
    """A UTIA EXR file (ZIP, ``float`` or ``half`` pixels) of (82944, 3) values in grid order."""
    import OpenEXR

    dtype = {"float": np.float32, "half": np.float16}[pixel_type]
    planes = _planes(values)
    chans = {c: np.ascontiguousarray(planes[k], dtype=dtype) for k, c in enumerate(CHANNELS)}
    buf = io.BytesIO()
    with OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}, chans) as f:
        f.write(buf)
    return buf.getvalue()
