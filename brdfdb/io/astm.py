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
The text, table and masking helpers it shares with the other readers live in
:mod:`brdfdb.io.text`, :mod:`brdfdb.io.table` and :mod:`brdfdb.io.common`.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from brdfdb.errors import BrdfdbError, FormatError
from brdfdb.io import isotropy
from brdfdb.io.common import MASKED_COUNT_KEY, QUOTE_CHARS, check_options, mask_in_place
from brdfdb.io.limits import check_max_samples, check_samples
from brdfdb.io.table import (
    ColumnPlan,
    RowLines,
    angles_in_radians,
    check_angle_unit_option,
    column_labels,
    decide_angle_unit,
    fill_table,
    is_number,
    plan_columns,
    unit_in_text,
)
from brdfdb.io.text import as_utf8, check_text_head, iter_lines, sniff_text, text_encoding
from brdfdb.measurement import Channels, Measurement, SourceInfo, band_name
from brdfdb.sanitize import shorten

FORMAT = "astm"
EXTENSIONS = (".astm",)

#: Header keys that may state the angle unit (module docstring, rule 3).
_UNIT_KEYS = {"ANGLE_UNIT", "ANGLE_UNITS", "ANGLES", "UNITS", "UNIT"}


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
        return [band_name(w) for w in ch.wavelengths_nm]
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
