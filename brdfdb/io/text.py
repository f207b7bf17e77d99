"""Text files as lines: the encoding decided (UTF-8, Latin-1, UTF-16/UTF-32), binary data refused,
lines split only at ``\n``/``\r\n``, decoded a chunk at a time.

Every text reader (:mod:`brdfdb.io.astm`, :mod:`brdfdb.io.gonio_csv`, the planner's reachable
list) and the file opener (:mod:`brdfdb.io`) read their bytes through these.
"""

from __future__ import annotations

import codecs
from collections.abc import Iterator

from brdfdb.errors import FormatError

#: Bytes of text decoded at a time (see :func:`iter_lines`).
TEXT_CHUNK = 1 << 18

#: Byte-order marks of UTF-32 (checked first: UTF-32LE's begins with UTF-16LE's) and UTF-16.
_BOMS = ((b"\xff\xfe\x00\x00", "utf-32", "UTF-32"), (b"\x00\x00\xfe\xff", "utf-32", "UTF-32"),
         (b"\xff\xfe", "utf-16", "UTF-16"), (b"\xfe\xff", "utf-16", "UTF-16"))

#: Bytes looked at for UTF-16 without a byte-order mark, and the share of zero high bytes that
#: marks it (ASCII and Latin-1 text: every high byte zero; a binary file has zero code units).
_UTF16_PROBE = 512
_UTF16_ZERO_SHARE = 0.75


def text_codec(data: bytes) -> tuple[str, str] | None:
    """(Python codec, name) of UTF-16/UTF-32 text, from a byte-order mark or, for UTF-16 without
    one, from the pattern of zero bytes in every other position; None for anything else.

    Windows tools ("Unicode" in Notepad, PowerShell's ``>``) write UTF-16 with a BOM; the NUL
    bytes of its ASCII characters made such a file "binary data"."""
    for bom, codec, name in _BOMS:
        if data.startswith(bom):
            return codec, name
    head = data[:_UTF16_PROBE]
    head = head[:len(head) - len(head) % 2]  # whole code units
    if len(head) < 4:
        return None
    units = [head[i:i + 2] for i in range(0, len(head), 2)]
    if b"\x00\x00" in units:  # a NUL character: not text
        return None
    for codec, high in (("utf-16-le", 1), ("utf-16-be", 0)):
        if sum(u[high] == 0 for u in units) >= _UTF16_ZERO_SHARE * len(units) and \
                all(u[1 - high] != 0 for u in units if u[high] == 0):
            return codec, "UTF-16"
    return None


def as_utf8(data: bytes, source: str, what: str) -> bytes:
    """UTF-16/UTF-32 text (:func:`text_codec`) re-encoded as UTF-8, so that the chunked line reader
    (:func:`iter_lines`) never cuts a code unit; any other bytes as they are."""
    found = text_codec(data)
    if found is None:
        return data
    codec, name = found
    try:
        text = data.decode(codec)
    except UnicodeDecodeError as exc:
        raise FormatError(source, f"byte {exc.start}", f"{name} text that does not decode "
                          f"({exc.reason}); save it as UTF-8 {what} text") from None
    nul = text.find("\x00")
    if nul >= 0:
        raise FormatError(source, f"character {nul}", f"binary data (NUL in {name} text); expected "
                          f"{what} text")
    return text.removeprefix("\ufeff").encode("utf-8")


def text_encoding(data: bytes, source: str, what: str) -> str:
    """``utf-8-sig`` if the whole file is UTF-8, else ``latin-1``; a NUL byte is refused.

    Checked a chunk at a time, so that the decision costs no copy of the file.
    """
    nul = data.find(b"\x00")
    if nul >= 0:
        raise FormatError(source, f"byte {nul}", f"binary data (NUL byte); expected {what} text")
    decoder = codecs.getincrementaldecoder("utf-8")()
    view = memoryview(data)
    try:
        for start in range(0, len(data), TEXT_CHUNK):
            decoder.decode(view[start:start + TEXT_CHUNK])
        decoder.decode(b"", final=True)
    except UnicodeDecodeError:
        return "latin-1"  # lab software often writes Latin-1 headers
    return "utf-8-sig"


def check_text_head(head: bytes, source: str, what: str) -> None:
    """Refuse a text format's file whose first bytes hold a NUL (binary data) before reading on;
    UTF-16/UTF-32 text (whose ASCII characters hold NUL bytes) is text."""
    if text_codec(head) is not None:
        return
    nul = head.find(b"\x00")
    if nul >= 0:
        raise FormatError(source, f"byte {nul}", f"binary data (NUL byte); expected {what} text")


def iter_lines(data: bytes, encoding: str) -> Iterator[tuple[int, str]]:
    """(line number from 1, line) as :func:`split_lines` gives them (lines end at ``\n`` or
    ``\r\n`` only), decoded about :data:`TEXT_CHUNK` bytes at a time so that the whole text never
    exists at once.

    Chunks end just after a ``\\n`` (or, in a file without any, a ``\\r``), so that no line
    break, ``\\r\\n`` included, and no UTF-8 sequence is cut.
    """
    pos, n, codec = 0, 0, encoding
    while pos < len(data):
        start = pos + TEXT_CHUNK - 1
        cut = data.find(b"\n", start)
        if cut < 0:
            cut = data.find(b"\r", start)
        end = len(data) if cut < 0 else cut + 1
        for line in split_lines(data[pos:end].decode(codec)):
            n += 1
            yield n, line
        pos, codec = end, "utf-8" if encoding == "utf-8-sig" else encoding  # a BOM only at the start


def sniff_text(head: bytes) -> str | None:
    """The first bytes of a file as text for sniffing (UTF-16/32 decoded, else Latin-1); None
    for binary data (a NUL byte outside UTF-16/32)."""
    found = text_codec(head)
    if found is not None:
        width = 4 if found[0] == "utf-32" else 2
        return head[:len(head) - len(head) % width].decode(found[0], errors="replace").removeprefix("\ufeff")
    return None if b"\x00" in head else head.decode("latin-1")


def split_lines(text: str) -> list[str]:
    """Lines ended by ``\\n`` or ``\\r\\n`` (a file with only ``\\r`` line ends: by ``\\r``).

    Not ``str.splitlines``: it also breaks at U+0085 (byte 0x85 of a Latin-1 header, "..." in
    Windows-1252), U+2028, U+2029, vertical tab, form feed and U+001C-U+001E, which split a
    header line in two and shifted every line number after it."""
    if "\n" not in text:
        lines = text.split("\r") if "\r" in text else [text]
    else:
        lines = text.split("\n")
        lines = [line[:-1] if line.endswith("\r") else line for line in lines]
    if lines and lines[-1] == "":
        lines.pop()
    return lines
