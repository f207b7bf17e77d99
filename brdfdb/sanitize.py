"""Safe file names from material names, for everything that writes files named after data.

Measurement names come from other labs' files and from users, so they may hold ``..``, path
separators, absolute paths, control characters, reserved Windows names or thousands of
characters. Reports and exporters turn them into file names only through this module:

- :func:`safe_filename` maps any name to one portable path component (ASCII letters, digits,
  ``-``, ``_``, ``.``; never ``.``/``..``, never hidden, never a Windows device name, at most
  :data:`MAX_STEM` characters) and resolves collisions against the names already taken;
- :func:`safe_join` joins a name under an output folder and refuses any result outside it.

Text written into files or shown to people goes through the second half of this module:
:func:`xml_text` (what XML 1.0 can hold),
:func:`display_text` (terminal lines: every unprintable character as an escape) and
:func:`neutralise_bidi` (report pages: bidirectional controls as escapes).

The mapping is deterministic (same name and same ``taken`` set, same result), so a re-run of an
export writes the same files. Distinct names that map to the same text are told apart by a
short hash of the original name, then by a counter.
"""

from __future__ import annotations

import hashlib
import re
import unicodedata
from pathlib import Path

from brdfdb.errors import BrdfdbError

#: Longest stem kept from a name; leaves room for a hash, a counter and a long extension
#: within the 255-byte limit of common file systems.
MAX_STEM = 80

#: Stem used when nothing printable is left of a name.
EMPTY_STEM = "unnamed"

#: Device names that Windows refuses as file names whatever the extension (case-insensitive).
_WINDOWS_RESERVED = {"con", "prn", "aux", "nul", *(f"com{i}" for i in range(1, 10)),
                     *(f"lpt{i}" for i in range(1, 10))}

_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")
_SAFE_EXT = re.compile(r"^\.[A-Za-z0-9]{1,16}(\.[A-Za-z0-9]{1,16})?$")


def _stem(name: str) -> str:
    """Portable text of a name: accents folded to ASCII, every other run of odd characters -> ``_``."""
    folded = unicodedata.normalize("NFKD", name).encode("ascii", "ignore").decode("ascii")
    text = _UNSAFE.sub("_", folded).strip("._-")  # no hidden files, no '.' or '..'
    text = re.sub(r"\.{2,}", ".", text)  # 'a..b' would read as a traversal to a careless eye
    text = text[:MAX_STEM].rstrip("._-")
    if not text:
        return EMPTY_STEM
    if text.split(".", 1)[0].lower() in _WINDOWS_RESERVED:
        text = f"file_{text}"
    return text


def _short_hash(name: str) -> str:
    return hashlib.sha256(name.encode("utf-8", "surrogatepass")).hexdigest()[:8]


def safe_filename(name: str, taken: set[str] | None = None, ext: str = "") -> str:
    """One safe file name for ``name`` (with extension ``ext``, e.g. ``".html"``).

    ``taken`` holds the file names already used in the same folder; the result is added to it,
    so a loop over names gets distinct files. Comparison is case-insensitive, for case-folding
    file systems (macOS, Windows). A name whose file name is taken gets ``-<8 hex digits of the
    sha256 of the name>`` (then ``-2``, ``-3``...), so distinct names stay distinct.
    """
    if ext and not _SAFE_EXT.match(ext):
        raise BrdfdbError(f"unsafe file extension {ext!r}; expected e.g. '.html'")
    stem = _stem(name)
    used = {t.lower() for t in taken} if taken is not None else set()
    candidate = f"{stem}{ext}"
    k = 1
    while candidate.lower() in used:
        suffix = "" if k == 1 else f"-{k}"
        candidate = f"{stem}-{_short_hash(name)}{suffix}{ext}"
        k += 1
    if taken is not None:
        taken.add(candidate)
    return candidate


def safe_join(root: Path | str, name: str) -> Path:
    """``root / name`` for a name that must stay inside ``root`` (subfolders allowed).

    Raises BrdfdbError for an absolute ``name``, a ``..`` component, a NUL or control
    character, or a result that resolves (symbolic links included) outside ``root``.
    Use it on names built from :func:`safe_filename`, as a last line of defence.
    """
    root_path = Path(root)
    if not name or any(ord(ch) < 32 or ord(ch) == 127 for ch in name):
        raise BrdfdbError(f"{root_path}: refusing to write {name!r}: empty or control characters")
    rel = Path(name)
    if rel.is_absolute() or rel.anchor or ".." in rel.parts or "\\" in name:
        raise BrdfdbError(f"{root_path}: refusing to write {name!r} outside the output folder")
    base = root_path.resolve()
    target = (base / rel).resolve()
    if target != base and base not in target.parents:
        raise BrdfdbError(f"{root_path}: refusing to write {name!r}: it resolves to {target}, "
                          "outside the output folder")
    return base / rel


#: Longest message or status line printed (characters): a hostile file's names or counts can
#: otherwise make one error line megabytes long.
MAX_LINE = 500


def shorten(text: str, limit: int = MAX_LINE) -> str:
    """``text`` if at most ``limit`` characters, else its start and end around an ellipsis and a
    count of what was left out (``abc … [1,234 characters left out] … xyz``), at most ``limit``."""
    if len(text) <= limit:
        return text
    marker = f" … [{len(text):,} characters, {{:,}} left out] … "
    keep = max(0, limit - len(marker.format(len(text))))
    head, tail = keep - keep // 3, keep // 3
    cut = len(text) - head - tail
    return f"{text[:head]}{marker.format(cut)}{text[len(text) - tail:] if tail else ''}"

# ---------------------------------------------------------------------------------------------
# Text inside files and on screen
#
# Names and metadata come from other labs' files, so they may hold any code point. Each output
# format has its own rules (the exporters apply them: XML 1.0 here, pbrt-v4 and Mitsuba in their
# modules); text shown to people (terminal, report) never carries characters that reorder or
# hide what is around them.

#: Shown when a character cannot be written at all (a control character in XML 1.0, a lone
#: surrogate anywhere): U+FFFD REPLACEMENT CHARACTER, visible and never a markup character.
REPLACEMENT = "\ufffd"

#: Unicode bidirectional embedding, override and isolate controls (UAX #9, "Explicit
#: Directional Formatting"): LRE RLE PDF LRO RLO (U+202A-U+202E) and LRI RLI FSI PDI
#: (U+2066-U+2069). In displayed text they reorder what follows them ("Trojan Source",
#: CVE-2021-42574), so a name holding one can make a report or a terminal line read wrongly.
BIDI_CONTROLS = frozenset(chr(c) for c in (*range(0x202A, 0x202F), *range(0x2066, 0x206A)))


def _xml_char_ok(ch: str) -> bool:
    """XML 1.0 (Fifth Edition) ``Char``: #x9 | #xA | #xD | [#x20-#xD7FF] | [#xE000-#xFFFD] |
    [#x10000-#x10FFFF]. Nothing else may appear in a document, not even as ``&#N;``."""
    c = ord(ch)
    return c in (0x9, 0xA, 0xD) or 0x20 <= c <= 0xD7FF or 0xE000 <= c <= 0xFFFD or c >= 0x10000


def xml_text(text: str) -> str:
    """``text`` with every character XML 1.0 cannot hold (C0 controls other than tab and line
    breaks, lone surrogates, U+FFFE/U+FFFF) replaced by :data:`REPLACEMENT`."""
    if all(_xml_char_ok(ch) for ch in text):
        return text
    return "".join(ch if _xml_char_ok(ch) else REPLACEMENT for ch in text)


def _escape_char(ch: str) -> str:
    c = ord(ch)
    if 0xDC80 <= c <= 0xDCFF:  # a byte that is not UTF-8 (a path or argv, os.fsdecode): the byte
        return f"\\x{c - 0xDC00:02x}"
    return f"\\x{c:02x}" if c < 0x100 else f"\\u{c:04x}" if c < 0x10000 else f"\\U{c:08x}"


def display_text(text: object) -> str:
    """Text for a terminal or a page: control characters, bidirectional controls and every other
    unprintable character (line breaks included) shown as Python-style escapes (``\\x1b``,
    ``\\u202e``), never sent, so no name can move the cursor, recolour the terminal or reorder
    the text around it. Spaces and printable characters (accents, CJK, emoji) stay as they are."""
    s = str(text)
    if s.isprintable():  # the common case: nothing to do (a space is printable)
        return s
    return "".join(ch if ch.isprintable() else _escape_char(ch) for ch in s)


def neutralise_bidi(text: str) -> str:
    """``text`` with each bidirectional control (:data:`BIDI_CONTROLS`) shown as its escape
    (``\\u202e``), everything else unchanged (for pages, where line breaks are markup's job)."""
    if not any(ch in BIDI_CONTROLS for ch in text):
        return text
    return "".join(_escape_char(ch) if ch in BIDI_CONTROLS else ch for ch in text)


def page_text(value: object) -> object:
    """Jinja's ``finalize`` for report pages: every ``{{ ... }}`` string with its bidirectional
    controls neutralised (:func:`neutralise_bidi`) before autoescaping; markup stays markup
    (``type(value)(...)`` keeps ``markupsafe.Markup``), anything else is left as it is."""
    if isinstance(value, str) and any(ch in BIDI_CONTROLS for ch in value):
        return type(value)(neutralise_bidi(value))
    return value
