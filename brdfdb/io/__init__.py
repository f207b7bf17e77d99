"""Readers of goniometric file formats, one module per format, all producing a Measurement.

Each reader module defines ``FORMAT`` (its name), ``EXTENSIONS``, ``sniff(head: bytes) -> bool``
(does the start of a file look like this format),
``read(data: bytes, source: str, **options) -> Measurement`` (``source`` names the file in
messages; every reader takes the ``max_samples`` option of :mod:`brdfdb.io.limits`) and may
define ``check_head(head, size, source)`` (refuse a file from its first bytes and its size, before
the rest is read), ``TEXT = "<kind of text>"`` (a NUL byte anywhere means binary data, refused)
and ``table(data, source)`` (the file's own BRDF, evaluable anywhere: :func:`source_table`). Readers
never see the file system, so the store hashes exactly the bytes parsed; only this module opens
files, and only regular ones (:func:`read_file`).
"""

from __future__ import annotations

import hashlib
import os
import stat
from pathlib import Path
from types import ModuleType

from brdfdb.errors import BrdfdbError, FormatError
from brdfdb.io.limits import BYTES_PER_SAMPLE, check_max_samples, max_file_bytes
from brdfdb.io.text import text_codec
from brdfdb.measurement import Measurement
from brdfdb.registry import ModuleRegistry

#: format name -> module in brdfdb.io; auto-detection tries them in this order.
READERS = ModuleRegistry("brdfdb.io", {
    "rgl": "rgl",
    "merl": "merl",
    "astm": "astm",
    "csv": "gonio_csv",
    "utia": "utia",
}, "format")

FORMATS: tuple[str, ...] = READERS.names

#: Bytes read for sniffing (and for each reader's ``check_head``) before the rest of a file.
SNIFF_BYTES = 4096

#: Bytes per read call when a file is read or scanned.
READ_CHUNK = 1 << 20


def reader(fmt: str) -> ModuleType:
    """The reader module for a format name."""
    return READERS.load(fmt)


def source_table(fmt: str, data: bytes, source: str) -> object | None:
    """The file's own continuous BRDF, for formats whose files define one (a reader's optional
    ``table(data, source)``: RGL's warped tables), else None. ``source`` names the file in messages."""
    make = getattr(reader(fmt), "table", None) if fmt in READERS else None
    return None if make is None else make(data, source)


def detect_format(data: bytes, source: str) -> str:
    """The format of file contents, from their first bytes and then the file extension."""
    head = data[:SNIFF_BYTES]
    for fmt in FORMATS:
        if reader(fmt).sniff(head):
            return fmt
    suffix = Path(source).suffix.lower()
    for fmt in FORMATS:
        if suffix in reader(fmt).EXTENSIONS:
            return fmt
    raise FormatError(source, None, f"unknown format (tried {', '.join(FORMATS)}); "
                      "pass --format to say which it is")


def _kind(mode: int) -> str:
    """What a non-regular file is, in words."""
    for test, word in ((stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return word
    return "not a regular file"


def _refuse_unless_regular(path: Path, mode: int) -> None:
    if stat.S_ISDIR(mode):
        raise BrdfdbError(f"{path}: is a directory, expected a measurement file")
    if not stat.S_ISREG(mode):
        raise BrdfdbError(f"{path}: is {_kind(mode)}, not a regular file; brdfdb reads only "
                          "regular measurement files")


def _open_regular(path: Path) -> tuple[int, int]:
    """(file descriptor, size) of a regular file, opened for reading.

    The file's type is checked before it is opened (a socket cannot be opened at all) and again
    on the open descriptor (it may have been replaced in between). O_NONBLOCK: opening a FIFO
    with no writer then returns at once instead of blocking forever.
    """
    try:
        _refuse_unless_regular(path, os.stat(path).st_mode)
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise BrdfdbError(f"{path}: no such file") from None
    except OSError as exc:
        raise BrdfdbError(f"{path}: cannot read: {exc.strerror}") from None
    st = os.fstat(fd)
    try:
        _refuse_unless_regular(path, st.st_mode)
    except BrdfdbError:
        os.close(fd)
        raise
    return fd, st.st_size


def _pread(fd: int, n: int, offset: int) -> bytes:
    """Up to ``n`` bytes at ``offset`` (os.pread where the platform has it)."""
    if hasattr(os, "pread"):
        return os.pread(fd, n, offset)
    os.lseek(fd, offset, os.SEEK_SET)
    return os.read(fd, n)


def _read_exactly(fd: int, offset: int, n: int) -> bytes:
    """Up to ``n`` bytes from ``offset`` (fewer at the end of the file).

    One read call first: for a regular file it returns everything, with no copy; the loop (and
    its join) is for platforms that return less.
    """
    first = _pread(fd, n, offset)
    if len(first) == n or not first:
        return first
    parts, got = [first], len(first)
    while got < n:
        chunk = _pread(fd, min(n - got, READ_CHUNK), offset + got)
        if not chunk:
            break
        parts.append(chunk)
        got += len(chunk)
    return b"".join(parts)


def _wide_text(head: bytes) -> bool:
    """Whether a file's first bytes are UTF-16/UTF-32 text (the text readers' own test)."""
    return text_codec(head) is not None


def _first_nul(fd: int, size: int) -> int:
    """Offset of the first NUL byte of a file (-1 if none), read in chunks, nothing kept."""
    for offset in range(0, size, READ_CHUNK):
        at = _pread(fd, READ_CHUNK, offset).find(b"\x00")
        if at >= 0:
            return offset + at
    return -1


def read_file(path: Path, fmt: str = "auto", max_samples: int | None = None) -> tuple[bytes, str]:
    """(the whole file, its format), refusing a bad file on its first bytes where possible.

    Only regular files are read. The first :data:`SNIFF_BYTES` decide the format and go to the
    reader's ``check_head`` (magic, header sizes) before anything else is read; a file larger
    than the limit for ``max_samples`` is refused unread, and a text format's file is scanned for
    NUL bytes (binary data) in chunks before it is read whole.
    """
    limit = max_file_bytes(check_max_samples(max_samples, str(path)))
    fd, size = _open_regular(path)
    source = str(path)
    try:
        if size == 0:
            raise FormatError(source, "byte 0", "file is empty")
        head = _pread(fd, SNIFF_BYTES, 0)
        if fmt == "auto":
            fmt = detect_format(head, source)
        module = reader(fmt)
        check_head = getattr(module, "check_head", None)
        if check_head is not None:
            check_head(head, size, source)
        if size > limit:
            raise FormatError(source, None, f"file of {size:,} bytes, over the limit of {limit:,} "
                              f"({BYTES_PER_SAMPLE} bytes per allowed sample); pass --max-samples "
                              "to raise it")
        text_kind = getattr(module, "TEXT", None)
        # UTF-16/UTF-32 text holds NUL bytes; the reader decodes it and checks for NUL characters
        if text_kind and not _wide_text(head) and (nul := _first_nul(fd, size)) >= 0:
            raise FormatError(source, f"byte {nul}", f"binary data (NUL byte); expected {text_kind} text")
        data = _read_exactly(fd, 0, size + 1)  # one byte more: a file that grew is refused
    except OSError as exc:
        raise BrdfdbError(f"{path}: cannot read: {exc.strerror}") from None
    finally:
        os.close(fd)
    if len(data) != size:
        raise BrdfdbError(f"{path}: changed size while being read ({size:,} bytes, then {len(data):,})")
    return data, fmt


def read_bytes(path: Path, max_samples: int | None = None) -> bytes:
    """The whole (regular) file, of any content, within the size limit for ``max_samples``."""
    limit = max_file_bytes(check_max_samples(max_samples, str(path)))
    fd, size = _open_regular(path)
    try:
        if size > limit:
            raise FormatError(str(path), None, f"file of {size:,} bytes, over the limit of {limit:,}")
        data = _read_exactly(fd, 0, size)
    except OSError as exc:
        raise BrdfdbError(f"{path}: cannot read: {exc.strerror}") from None
    finally:
        os.close(fd)
    if not data:
        raise FormatError(str(path), "byte 0", "file is empty")
    return data


def read_measurement(path: Path | str, fmt: str = "auto", name: str | None = None,
                     **options: object) -> Measurement:
    """Read one file into a Measurement (format detected unless given).

    ``max_samples`` (an option every reader takes) bounds what the file may make brdfdb
    allocate (:mod:`brdfdb.io.limits`); it also bounds the file's size.
    """
    path = Path(path)
    data, fmt = read_file(path, fmt, options.get("max_samples"))  # type: ignore[arg-type]
    source = str(path)
    m = reader(fmt).read(data, source, **options)
    m.source.file_name = path.name
    m.source.format = fmt
    m.source.sha256 = hashlib.sha256(data).hexdigest()
    m.source.data = data
    if name:
        m.name = name
    return m
