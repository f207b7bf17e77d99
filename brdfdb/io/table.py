"""Text tables of goniometric samples: numbers parsed with line and column in every error, the
four angle columns (names, units, ranges) and the channel columns.

Shared by the text readers (:mod:`brdfdb.io.astm`, :mod:`brdfdb.io.gonio_csv`) and the planner's
reachable list (:mod:`brdfdb.plan.candidates`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from brdfdb.errors import BrdfdbError, FormatError
from brdfdb.io.common import QUOTE_CHARS
from brdfdb.io.limits import check_channels
from brdfdb.measurement import Channels
from brdfdb.safemath import FloatArray
from brdfdb.sanitize import shorten

#: Printed angles are rounded (Cornell prints 6 decimals: pi/2 -> 1.570796, pi -> 3.141593),
#: so range checks allow this much slack in radians before refusing a value.
ANGLE_TOL_RAD = 1e-5

#: Longest field that the vectorised number parser takes (longer ones are parsed one by one).
FAST_FIELD_CHARS = 64

#: Fields converted to numbers per block (see :func:`fill_table`): about 1 MB of Python strings.
FIELDS_PER_BLOCK = 1 << 14

#: Longest list of column names quoted in a message.
LIST_CHARS = 200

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
_UNIT_IN_TEXT = re.compile(r"\b(deg|degrees?|rad|radians?)\b", re.IGNORECASE)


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
