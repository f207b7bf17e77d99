"""Readers of goniometric file formats, one module per format, all producing a Measurement.

Each reader module defines ``FORMAT`` (its name), ``EXTENSIONS``, ``sniff(head: bytes) -> bool``
(does the start of a file look like this format) and
``read(data: bytes, source: str, **options) -> Measurement`` (``source`` names the file in
messages). Readers never see the file system, so the store hashes exactly the bytes parsed.
"""

from __future__ import annotations

import hashlib
import importlib
from pathlib import Path
from types import ModuleType

from brdfdb.errors import BrdfdbError, FormatError
from brdfdb.measurement import Measurement

#: format name -> module in brdfdb.io; auto-detection tries them in this order.
_READER_MODULES: dict[str, str] = {
    "rgl": "rgl",
    "merl": "merl",
    "astm": "astm",
    "csv": "gonio_csv",
}

FORMATS: tuple[str, ...] = tuple(_READER_MODULES)

#: Bytes read for sniffing.
SNIFF_BYTES = 4096


def reader(fmt: str) -> ModuleType:
    """The reader module for a format name."""
    if fmt not in _READER_MODULES:
        raise BrdfdbError(f"unknown format {fmt!r}; known formats: {', '.join(FORMATS)}")
    return importlib.import_module(f"brdfdb.io.{_READER_MODULES[fmt]}")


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


def read_bytes(path: Path) -> bytes:
    """The whole file, with clear errors for the usual mistakes."""
    if not path.exists():
        raise BrdfdbError(f"{path}: no such file")
    if path.is_dir():
        raise BrdfdbError(f"{path}: is a directory, expected a measurement file")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise BrdfdbError(f"{path}: cannot read: {exc.strerror}") from None
    if not data:
        raise FormatError(str(path), "byte 0", "file is empty")
    return data


def read_measurement(path: Path | str, fmt: str = "auto", name: str | None = None,
                     **options: object) -> Measurement:
    """Read one file into a Measurement (format detected unless given)."""
    path = Path(path)
    data = read_bytes(path)
    source = str(path)
    if fmt == "auto":
        fmt = detect_format(data, source)
    m = reader(fmt).read(data, source, **options)
    m.source.file_name = path.name
    m.source.format = fmt
    m.source.sha256 = hashlib.sha256(data).hexdigest()
    m.source.data = data
    if name:
        m.name = name
    return m
