"""ASTM E1392 goniometric text files (reader and writer).

Format: ASTM E1392-96, "Standard Practice for Angle Resolved Optical Scatter Measurements on
Specular or Diffuse Surfaces", as written by the Cornell/Kodak gonioreflectometer (see
``shared/data/README.md``)::

    SAMPLE_NAME Cayman Metallic        <- header: ``KEY value`` lines, blank lines allowed
    NUM_POINTS 1439
    VARS theta_i,phi_i,theta_s,phi_s,400nm,...,700nm

    0.872665,0.000000,0.573513,0.000000,0.000874,...   <- NUM_POINTS comma-separated rows

``VARS`` names the columns in any order. Outgoing angles may be called ``theta_s``/``phi_s``,
``theta_r``/``phi_r``, ``theta_o``/``phi_o`` or ``theta_v``/``phi_v``. Value columns are
wavelengths (``400nm``, ``400``, ``400.5 nm``) -> spectral channels, or ``R,G,B`` /
``red,green,blue`` in any order -> linear RGB, or any other names -> named channels.
Both directions point away from the surface (phi_i = 0, mirror at phi_s = 180 deg), which is
DESIGN.md's wi/wo frame, so angles are taken as they are.

Angle unit, in order of precedence:

1. the ``angle_unit`` reader option (``"degrees"``/``"radians"``);
2. a unit in the ``VARS`` names: ``theta_i_deg``, ``theta_i deg``, ``theta_i(deg)``,
   ``theta_i[rad]`` (``deg``, ``degree(s)``, ``rad``, ``radian(s)``);
3. a header key ``ANGLE_UNIT``, ``ANGLE_UNITS``, ``ANGLES``, ``UNITS`` or ``UNIT`` whose value
   contains one of those words (a ``UNITS 1/sr`` line is ignored);
4. otherwise decided from the values (:func:`decide_angle_unit`), recorded as not stated.

Every header line is kept verbatim in ``metadata`` (a repeated key keeps all its values,
joined with newlines). Negative, NaN and infinite values are invalid (masked); their count is
``metadata["brdfdb.masked_count"]``.

The text-table helpers here (number parsing with line/column errors, angle units and ranges,
channel names) are shared with :mod:`brdfdb.io.gonio_csv`.
"""

from __future__ import annotations

import codecs
import math
import re
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from brdfdb.errors import BrdfdbError, FormatError
from brdfdb.io import isotropy
from brdfdb.io.limits import check_channels, check_max_samples, check_samples
from brdfdb.measurement import Channels, Measurement, SourceInfo, mask_invalid
from brdfdb.safemath import FloatArray
from brdfdb.sanitize import shorten

FORMAT = "astm"
EXTENSIONS = (".astm",)

#: Printed angles are rounded (Cornell prints 6 decimals: pi/2 -> 1.570796, pi -> 3.141593),
#: so range checks allow this much slack in radians before refusing a value.
ANGLE_TOL_RAD = 1e-5

#: Longest field that the vectorised number parser takes (longer ones are parsed one by one).
FAST_FIELD_CHARS = 64

#: Bytes of text decoded at a time (see :func:`iter_lines`).
TEXT_CHUNK = 1 << 18

#: Fields converted to numbers per block (see :func:`fill_table`): about 1 MB of Python strings.
FIELDS_PER_BLOCK = 1 << 14

#: Longest piece of file text quoted in a message.
QUOTE_CHARS = 40

#: Longest list of column names quoted in a message.
LIST_CHARS = 200

#: Metadata key for the number of masked (sample, channel) entries.
MASKED_COUNT_KEY = "brdfdb.masked_count"

#: Column roles, in Measurement.angles order.
ANGLE_ROLES = ("theta_i", "phi_i", "theta_o", "phi_o")

_UNIT_WORDS = {"deg": "degrees", "degree": "degrees", "degrees": "degrees",
               "rad": "radians", "radian": "radians", "radians": "radians"}
_UNIT_RE = r"(deg|degrees?|rad|radians?)"
_ANGLE_NAME = re.compile(
    r"^(theta|phi)[_ ]?(i|in|s|r|o|out|v)"
    rf"(?:[_ ]*{_UNIT_RE}|\s*\[\s*{_UNIT_RE}\s*\]|\s*\(\s*{_UNIT_RE}\s*\))?$",
    re.IGNORECASE,
)
_OUT_SUFFIXES = {"s", "r", "o", "out", "v"}
_WAVELENGTH_NAME = re.compile(r"^(\d+(?:\.\d*)?)\s*(?:nm)?$", re.IGNORECASE)
_NUMBER = re.compile(r"^[+-]?(?:(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?|nan|inf|infinity)$", re.IGNORECASE)
_UNIT_KEYS = {"ANGLE_UNIT", "ANGLE_UNITS", "ANGLES", "UNITS", "UNIT"}
_UNIT_IN_TEXT = re.compile(r"\b(deg|degrees?|rad|radians?)\b", re.IGNORECASE)


# ---------------------------------------------------------------------------------------------
# Shared text-table helpers (also used by brdfdb.io.gonio_csv)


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


def decode_text(data: bytes, source: str, what: str) -> str:
    """Bytes -> str: UTF-16/UTF-32 (:func:`text_codec`), else UTF-8, else Latin-1; a NUL byte in
    anything else means a binary file, refused."""
    data = as_utf8(data, source, what)
    return data.decode(text_encoding(data, source, what))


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


def is_number(field: str) -> bool:
    """Does a field look like a decimal number (nan/inf included)?"""
    return _NUMBER.match(field.strip()) is not None


def parse_number_rows(rows: list[list[str]], line_numbers: list[int], columns: list[str],
                      source: str) -> FloatArray:
    """(N, len(columns)) float64 from rows of text fields, with line/column errors.

    Every row must have exactly ``len(columns)`` fields. The fast path lets numpy convert all
    fields at once; only when that fails are the fields checked one by one to name the culprit.
    """
    ncol = len(columns)
    for fields, line in zip(rows, line_numbers, strict=True):
        if len(fields) != ncol:
            raise FormatError(source, f"line {line}", f"expected {ncol} fields, found {len(fields)}")
    flat = [f for fields in rows for f in fields]
    if not flat:
        return np.zeros((0, ncol))
    # numpy (like float()) would accept 1_000; and numpy makes a fixed-width string array, so
    # one very long field would cost its length times the number of fields in memory
    if max(map(len, flat)) <= FAST_FIELD_CHARS and not any("_" in f for f in flat):
        try:
            return np.asarray(flat).astype(np.float64).reshape(len(rows), ncol)
        except ValueError:
            pass
    for fields, line in zip(rows, line_numbers, strict=True):
        for j, f in enumerate(fields):
            if not is_number(f):
                raise FormatError(source, f"line {line}, column {j + 1} ({columns[j]})",
                                  f"expected a number, found {f.strip()[:40]!r}")
    return np.array([float(f) for f in flat]).reshape(len(rows), ncol)  # all checked above


class RowLines:
    """Line number of the i-th data row, found again by a new pass over the rows when asked.

    Only error messages need it, so no array of line numbers is kept (4-8 bytes a row).
    """

    def __init__(self, rows: Callable[[], Iterable[tuple[int, list[str]]]]) -> None:
        self._rows = rows

    def __getitem__(self, i: int) -> int:
        for k, (n, _) in enumerate(self._rows()):
            if k == i:
                return n
        raise IndexError(i)


def fill_table(rows: Iterable[tuple[int, list[str]]], n_rows: int, names: list[str],
               plan: ColumnPlan, source: str) -> tuple[FloatArray, FloatArray]:
    """(angles (N, 4), channel values (N, C)) of the ``n_rows`` data rows.

    The rows (line number, fields) are parsed in blocks of about :data:`FIELDS_PER_BLOCK` fields
    straight into the output arrays, so that the Python strings of only one block are alive at a
    time (memory: the output plus a fixed block, not the 30-80 times the text it used to be).
    """
    angles = np.empty((n_rows, len(ANGLE_ROLES)))
    values = np.empty((n_rows, len(plan.channel_cols)))
    block: list[list[str]] = []
    block_lines: list[int] = []
    done = fields = 0

    def flush() -> int:
        table = parse_number_rows(block, block_lines, names, source)
        k = len(block)
        angles[done:done + k] = table[:, plan.angle_cols]
        values[done:done + k] = table[:, plan.channel_cols]
        block.clear()
        block_lines.clear()
        return k

    for n, row in rows:
        if done + len(block) >= n_rows:
            raise BrdfdbError(f"{source}: more data rows than counted ({n_rows:,}); the file changed?")
        block.append(row)
        block_lines.append(n)
        fields += len(row)
        if fields >= FIELDS_PER_BLOCK:
            done += flush()
            fields = 0
    done += flush()
    if done != n_rows:
        raise BrdfdbError(f"{source}: {done:,} data rows, {n_rows:,} counted; the file changed?")
    return angles, values


def mask_in_place(raw: FloatArray) -> tuple[FloatArray, np.ndarray, int]:
    """:func:`masked_values` without a second copy of the values: (raw cleaned, valid, masked).

    Same rule as :func:`brdfdb.measurement.mask_invalid`: NaN, infinite and negative values are
    invalid and become 0.
    """
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(raw) & (raw >= 0.0)
    raw[~valid] = 0.0
    return raw, valid, int(valid.size - np.count_nonzero(valid))


def unit_word(word: str | None) -> str | None:
    """'deg'/'Radians'/... -> 'degrees'/'radians' (None stays None)."""
    return None if word is None else _UNIT_WORDS[word.lower()]


def unit_in_text(text: str) -> str | None:
    """The angle unit named in free text (``degrees``, ``rad``...), None if none; both -> None."""
    found = {unit_word(w) for w in _UNIT_IN_TEXT.findall(text)}
    return found.pop() if len(found) == 1 else None


def parse_angle_name(name: str) -> tuple[str, str | None] | None:
    """('theta_o', 'degrees') for 'theta_s_deg'; None if the column is not an angle."""
    m = _ANGLE_NAME.match(name.strip())
    if m is None:
        return None
    kind, side = m.group(1).lower(), m.group(2).lower()
    role = f"{kind}_{'o' if side in _OUT_SUFFIXES else 'i'}"
    word = m.group(3) or m.group(4) or m.group(5)
    return role, unit_word(word)


@dataclass
class ColumnPlan:
    """Which column holds each angle role and each channel, and what the names said."""

    angle_cols: list[int]  # column index of theta_i, phi_i, theta_o, phi_o
    channel_cols: list[int]  # column index of each channel, in Channels order
    channels: Channels
    unit: str | None  # unit stated by the column names, if any


def plan_columns(names: list[str], source: str, where: str) -> ColumnPlan:
    """Sort header column names into the four angles and the channels."""
    check_channels(len(names) - len(ANGLE_ROLES), source, where)
    roles: dict[str, int] = {}
    units: set[str] = set()
    others: list[int] = []
    for j, name in enumerate(names):
        parsed = parse_angle_name(name)
        if parsed is None:
            others.append(j)
            continue
        role, unit = parsed
        if role in roles:
            first, second = (shorten(repr(n), QUOTE_CHARS) for n in (names[roles[role]], name))
            raise FormatError(source, where, f"two columns for {role}: {first} and {second}")
        roles[role] = j
        if unit:
            units.add(unit)
    missing = [r for r in ANGLE_ROLES if r not in roles]
    if missing:
        raise FormatError(source, where, f"no {', '.join(missing)} column; expected theta_i, phi_i, "
                          "theta_o (or theta_s/theta_r), phi_o (or phi_s/phi_r)")
    if len(units) > 1:
        raise FormatError(source, where, "angle columns disagree on the unit (degrees and radians)")
    if not others:
        raise FormatError(source, where, "no channel columns after the angles; expected wavelengths "
                          "(e.g. 550nm) or channel names (e.g. R,G,B)")
    channels, order = channels_from_names([names[j] for j in others], source, where)
    return ColumnPlan([roles[r] for r in ANGLE_ROLES], [others[k] for k in order], channels,
                      units.pop() if units else None)


def channels_from_names(names: list[str], source: str, where: str) -> tuple[Channels, list[int]]:
    """Channels for value-column names, and the column order that matches them.

    All wavelengths -> spectral, sorted by wavelength; exactly R,G,B or red,green,blue (any
    order, any case) -> RGB; anything else -> named channels in file order.
    """
    stripped = [n.strip() for n in names]
    if len({n.lower() for n in stripped}) != len(stripped):
        raise FormatError(source, where, f"repeated channel column in "
                          f"{shorten(','.join(stripped), LIST_CHARS)}")
    matches = [_WAVELENGTH_NAME.match(n) for n in stripped]
    if all(matches):
        wl = [float(m.group(1)) for m in matches if m]
        if len(set(wl)) != len(wl):
            raise FormatError(source, where, "the same wavelength appears twice")
        order = sorted(range(len(wl)), key=wl.__getitem__)
        try:  # the range check lives with Channels; the file and line are known here
            return Channels.spectral([wl[k] for k in order]), order
        except BrdfdbError as exc:
            raise FormatError(source, where, str(exc)) from None
    lower = [n.lower() for n in stripped]
    for rgb in (["r", "g", "b"], ["red", "green", "blue"]):
        if sorted(lower) == sorted(rgb):
            return Channels.rgb(), [lower.index(c) for c in rgb]
    return Channels(names=tuple(stripped)), list(range(len(stripped)))


def decide_angle_unit(theta: FloatArray, phi: FloatArray, source: str) -> str:
    """Radians or degrees from the values, for files that do not say.

    Radians if every |theta| <= pi/2 and every |phi| <= 2 pi (plus rounding slack ANGLE_TOL_RAD);
    degrees if some |theta| exceeds 2 pi (no radian polar angle can). Anything in between (e.g.
    theta up to 1.6 with phi up to 180) could be either, so the file must state its unit.
    """
    with np.errstate(invalid="ignore"):  # NaN angles are refused later, with their line
        t = float(np.max(np.abs(theta), initial=0.0, where=np.isfinite(theta)))
        p = float(np.max(np.abs(phi), initial=0.0, where=np.isfinite(phi)))
    if t <= math.pi / 2 + ANGLE_TOL_RAD and p <= 2 * math.pi + ANGLE_TOL_RAD:
        return "radians"
    if t > 2 * math.pi + ANGLE_TOL_RAD:
        return "degrees"
    raise FormatError(source, None, f"cannot tell whether angles are degrees or radians (largest "
                      f"|theta| {t:g}, largest |phi| {p:g}); state the unit in the file or pass angle_unit")


def angles_in_radians(raw: FloatArray, unit: str, line_numbers: Sequence[int] | RowLines, names: list[str],
                      source: str) -> FloatArray:
    """(N, 4) [theta_i, phi_i, theta_o, phi_o] in the file's unit -> radians, range-checked.

    theta must be in [0, 90 deg] and phi in [-360, 360 deg] (rounding slack allowed, theta then
    clipped into range); NaN or infinite angles are refused. ``names`` say where each of the
    four columns is, for messages (``column 3 (theta_s)``): see :func:`column_labels`.
    ``raw`` is converted in place, a column at a time (no copy of the table).
    """
    rad = raw
    limits = [(0.0, math.pi / 2), (-2 * math.pi, 2 * math.pi)] * 2
    for k, (lo, hi) in enumerate(limits):
        col = np.radians(raw[:, k]) if unit == "degrees" else raw[:, k]
        bad = ~np.isfinite(col) | (col < lo - ANGLE_TOL_RAD) | (col > hi + ANGLE_TOL_RAD)
        if np.any(bad):
            i = int(np.argmax(bad))
            where = f"line {line_numbers[i]}, {names[k]}"
            if not np.isfinite(raw[i, k]):
                raise FormatError(source, where, f"angle {raw[i, k]:g} is not a finite number")
            rng = f"[{math.degrees(lo):g}, {math.degrees(hi):g}] degrees"
            raise FormatError(source, where, f"angle {raw[i, k]:g} {unit} is not in {rng}")
        rad[:, k] = col  # after the check: messages quote the file's own number
    rad[:, 0] = np.clip(rad[:, 0], 0.0, math.pi / 2)
    rad[:, 2] = np.clip(rad[:, 2], 0.0, math.pi / 2)
    return rad


def column_labels(plan: ColumnPlan, names: list[str]) -> list[str]:
    """``column 3 (theta_s)`` for each angle column of a plan, for messages."""
    return [f"column {j + 1} ({names[j]})" for j in plan.angle_cols]


def check_angle_unit_option(value: object, source: str) -> str | None:
    """The ``angle_unit`` reader option: None/'auto' -> None, else 'degrees' or 'radians'."""
    if value is None or value == "auto":
        return None
    if isinstance(value, str) and value.lower() in _UNIT_WORDS:
        return unit_word(value)
    raise BrdfdbError(f"{source}: angle_unit must be 'degrees', 'radians' or 'auto', not {value!r}")


def check_options(options: dict, allowed: set[str], source: str) -> None:
    """Refuse reader options that this reader does not know (a typo would be silently ignored)."""
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise BrdfdbError(f"{source}: unknown reader option(s) {', '.join(unknown)}; "
                          f"known: {', '.join(sorted(allowed)) or 'none'}")


def masked_values(raw: FloatArray) -> tuple[FloatArray, np.ndarray, int]:
    """(clean values, valid mask, number masked) via measurement.mask_invalid."""
    values, valid = mask_invalid(raw)
    return values, valid, int(valid.size - np.count_nonzero(valid))


# ---------------------------------------------------------------------------------------------
# ASTM reader


@dataclass
class _Parsed:
    header: list[tuple[int, str, str]]  # (line, key, value)
    vars_line: int
    names: list[str]
    n_rows: int
    first_row_line: int
    last_row_line: int


def sniff(head: bytes) -> bool:
    """An ASTM file has a ``VARS`` (or ``NUM_POINTS``) header line among its first lines."""
    text = sniff_text(head)
    if text is None:
        return False
    return re.search(r"^\s*(VARS|NUM_POINTS)[ \t]", text, re.MULTILINE) is not None


#: A text format: the opener scans the whole file for NUL bytes before reading it.
TEXT = "ASTM E1392"


def check_head(head: bytes, size: int, source: str) -> None:
    """Refuse binary data from the file's first bytes, before the rest is read."""
    check_text_head(head, source, "ASTM E1392")


def _split_fields(line: str) -> list[str]:
    """Comma-separated fields (whitespace-separated if the line has no comma)."""
    fields = line.split(",") if "," in line else line.split()
    if len(fields) > 1 and fields[-1].strip() == "":
        fields = fields[:-1]  # tolerate one trailing comma
    return [f.strip() for f in fields]


def _is_data_line(line: str) -> bool:
    return is_number(_split_fields(line)[0])


def _scan_lines(data: bytes, encoding: str, source: str, max_samples: int) -> _Parsed:
    """First pass: the header, and the data rows counted (not parsed; nothing per row is kept).

    Every non-blank line from the first one that starts with a number on is a data row.
    """
    header: list[tuple[int, str, str]] = []
    vars_line = 0
    names: list[str] = []
    n_rows = first = last = 0
    for n, line in iter_lines(data, encoding):
        if not line.strip():
            continue
        if n_rows or _is_data_line(line):
            if not vars_line:
                raise FormatError(source, f"line {n}", "data row before any VARS line; expected "
                                  "'VARS theta_i,phi_i,theta_s,phi_s,<channels>' in the header")
            n_rows += 1
            first, last = first or n, n
            if n_rows > max_samples:
                raise FormatError(source, f"line {n}", f"more than {max_samples:,} data rows, the "
                                  "limit of samples; pass --max-samples to raise it")
            continue
        parts = line.strip().split(None, 1)
        key, value = parts[0], parts[1].strip() if len(parts) > 1 else ""
        header.append((n, key, value))
        if key.upper() == "VARS":
            if vars_line:
                raise FormatError(source, f"line {n}", f"second VARS line (first on line {vars_line})")
            vars_line, names = n, _split_fields(value)
    if not vars_line:
        raise FormatError(source, None, "no VARS line; expected 'VARS theta_i,phi_i,theta_s,phi_s,"
                          "<channels>' before the data")
    return _Parsed(header, vars_line, names, n_rows, first, last)


def _data_rows(data: bytes, encoding: str, first_row_line: int) -> Iterator[tuple[int, list[str]]]:
    """Second pass: (line, fields) of every data row (the rows :func:`_scan_lines` counted)."""
    for n, line in iter_lines(data, encoding):
        if n >= first_row_line and line.strip():
            yield n, _split_fields(line)


def _header_metadata(header: list[tuple[int, str, str]]) -> dict[str, str]:
    meta: dict[str, str] = {}
    for _, key, value in header:
        meta[key] = f"{meta[key]}\n{value}" if key in meta else value
    return meta


def _check_num_points(p: _Parsed, source: str, max_samples: int) -> None:
    for line, key, value in p.header:
        if key.upper() != "NUM_POINTS":
            continue
        if not re.fullmatch(r"\d+", value):
            raise FormatError(source, f"line {line}", f"NUM_POINTS must be a whole number, found "
                              f"{shorten(value, QUOTE_CHARS)!r}")
        if int(value) > max_samples:
            raise FormatError(source, f"line {line}", f"NUM_POINTS says {shorten(value, QUOTE_CHARS)} "
                              f"samples, over the limit of {max_samples:,}; pass --max-samples to raise it")
        if int(value) != p.n_rows:
            span = f" (lines {p.first_row_line}-{p.last_row_line})" if p.n_rows else ""
            raise FormatError(source, f"line {line}", f"NUM_POINTS says {int(value)} but the file has "
                              f"{p.n_rows} data rows{span}")


def _stated_unit(p: _Parsed, plan: ColumnPlan, option: str | None, source: str) -> str | None:
    """The unit the reader option, the VARS names or a header key states (None if none)."""
    if option:
        return option
    header_unit = None
    for line, key, value in p.header:
        if key.upper() in _UNIT_KEYS and (u := unit_in_text(value)):
            if header_unit and u != header_unit:
                raise FormatError(source, f"line {line}",
                                  f"{key} says {u} but an earlier line says {header_unit}")
            header_unit = u
    if plan.unit and header_unit and plan.unit != header_unit:
        raise FormatError(source, f"line {p.vars_line}",
                          f"VARS names say {plan.unit} but the header says {header_unit}")
    return plan.unit or header_unit


def read(data: bytes, source: str, **options: object) -> Measurement:
    """Parse an ASTM E1392 file (see the module docstring).

    Options: ``angle_unit``, ``max_samples`` (:mod:`brdfdb.io.limits`; NUM_POINTS and the rows
    are checked against it before any array is made).
    """
    check_options(options, {"angle_unit", "max_samples"}, source)
    option_unit = check_angle_unit_option(options.get("angle_unit"), source)
    max_samples = check_max_samples(options.get("max_samples"), source)
    data = as_utf8(data, source, "ASTM E1392")
    encoding = text_encoding(data, source, "ASTM E1392")
    p = _scan_lines(data, encoding, source, max_samples)
    _check_num_points(p, source, max_samples)
    where = f"line {p.vars_line} (VARS)"
    plan = plan_columns(p.names, source, where)
    if not p.n_rows:
        raise FormatError(source, None, "no data rows after the header")
    check_samples(p.n_rows, len(plan.channels), max_samples, source, where)
    def rows() -> Iterator[tuple[int, list[str]]]:
        return _data_rows(data, encoding, p.first_row_line)

    raw_angles, raw = fill_table(rows(), p.n_rows, p.names, plan, source)
    row_lines = RowLines(rows)
    unit = _stated_unit(p, plan, option_unit, source)
    stated = unit is not None
    if unit is None:
        unit = decide_angle_unit(raw_angles[:, [0, 2]], raw_angles[:, [1, 3]], source)
    angles = angles_in_radians(raw_angles, unit, row_lines, column_labels(plan, p.names), source)
    del raw_angles
    values, valid, n_masked = mask_in_place(raw)
    meta = _header_metadata(p.header)
    meta[MASKED_COUNT_KEY] = str(n_masked)
    isotropic, basis = isotropy.decide(angles, values, valid)
    return Measurement(
        name=Path(source).stem, angles=angles, values=values, valid=valid, channels=plan.channels,
        source=SourceInfo(file_name=Path(source).name, format=FORMAT, angle_unit=unit,
                          angle_unit_stated=stated),
        metadata=meta, description=meta.get("SAMPLE_NAME", "").split("\n")[0],
        isotropic=isotropic, isotropy_basis=basis,
    )


# ---------------------------------------------------------------------------------------------
# ASTM writer

#: Header keys the writer regenerates (or drops, as the angles are always written in radians).
_REGENERATED = {"NUM_POINTS", "VARS"} | _UNIT_KEYS

#: Written for invalid entries: negative, so that the mask survives a round trip.
INVALID_VALUE = -1.0


def _header_lines(m: Measurement) -> list[str]:
    lines = []
    for key, value in m.metadata.items():
        if key.startswith("brdfdb.") or key.upper() in _REGENERATED:
            continue
        token = re.sub(r"\s+", "_", key.strip()) or "KEY"
        lines += [f"{token} {v}".rstrip() for v in value.split("\n")]
    if "SAMPLE_NAME" not in m.metadata and m.description:
        lines.append(f"SAMPLE_NAME {m.description.splitlines()[0]}")
    return lines


def _channel_names(ch: Channels) -> list[str]:
    if ch.wavelengths_nm is not None:
        return [f"{w:g}nm" for w in ch.wavelengths_nm]
    bad = [n for n in ch.names if not n or re.search(r"[\s,]", n)]
    if bad:
        raise BrdfdbError(f"cannot write channel name {bad[0]!r} to ASTM (no commas or spaces allowed)")
    return list(ch.names)


def write(m: Measurement) -> bytes:
    """ASTM E1392 text of a measurement: header from metadata, angles in radians.

    Values are written with repr (shortest exact float64 text), so reading the file back gives
    the same angles and values bit for bit; invalid entries are written as -1.
    """
    names = ["theta_i", "phi_i", "theta_s", "phi_s", *_channel_names(m.channels)]
    lines = _header_lines(m)
    lines += [f"NUM_POINTS {m.n_samples}", f"VARS {','.join(names)}", ""]
    table = np.concatenate([m.angles, np.where(m.valid, m.values, INVALID_VALUE)], axis=1)
    lines += [",".join(map(repr, row)) for row in table.tolist()]
    return ("\n".join(lines) + "\n").encode("utf-8")
