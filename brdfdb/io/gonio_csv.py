"""Goniometer CSV/TSV exports (reader and writer): one row per direction pair.

There is no standard; this is the common shape of lab instrument exports::

    # sample_name: red paint          <- optional '# key: value' lines -> metadata
    # units: degrees                  <- angle unit for every angle column
    # values: brdf_cos                <- values are BRDF*cos(theta_o): divided at ingest
    theta_i_deg,phi_i_deg,theta_o_deg,phi_o_deg,R,G,B
    30,0,30,180,0.51,0.42,0.33

Accepted spellings:

- Angle columns (any order, any case): ``theta_i``/``phi_i`` (also ``theta_in``), outgoing
  ``theta_o``, ``theta_r``, ``theta_s``, ``theta_v``, ``theta_out`` (same for phi); the
  underscore may be a space or absent (``thetai``).
- Units in a column name: ``theta_i_deg``, ``theta_i deg``, ``theta_i [deg]``, ``theta_i (rad)``
  with ``deg``/``degree(s)``/``rad``/``radian(s)``; or a comment ``# units: degrees`` (also keys
  ``angle_unit(s)``, ``angles``). Names and comment must agree. Without either, the unit is
  decided from the values (:func:`brdfdb.io.astm.decide_angle_unit`) and recorded as not stated.
- Value columns: wavelengths (``550nm``, ``550 nm``, ``550``) -> spectral; ``R,G,B`` or
  ``red,green,blue`` -> linear RGB; other names -> named channels.
- ``# values:`` ``brdf`` (the default) or ``brdf_cos`` (also ``brdf*cos``, ``brdf·cos``,
  ``brdf cos(theta_o)``); cos(theta_o) = 0 rows cannot be converted and are masked.
- Delimiter: tab if the header row has one, else semicolon, else comma (or the ``delimiter``
  option). ``#`` lines anywhere are comments; blank lines are skipped.

Negative, NaN and infinite values are invalid (masked), counted in ``brdfdb.masked_count``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from brdfdb.errors import BrdfdbError, FormatError
from brdfdb.io.astm import (
    MASKED_COUNT_KEY,
    angles_in_radians,
    check_angle_unit_option,
    check_options,
    column_labels,
    decide_angle_unit,
    decode_text,
    masked_values,
    parse_angle_name,
    parse_number_rows,
    plan_columns,
    sniff_text,
    split_lines,
    unit_in_text,
)
from brdfdb.measurement import BRDF, BRDF_COS_CONVERTED, Measurement, SourceInfo
from brdfdb.safemath import COS_EPSILON

FORMAT = "csv"
EXTENSIONS = (".csv", ".tsv", ".txt")

DELIMITERS = ("\t", ";", ",")
_UNIT_KEYS = {"units", "unit", "angle_unit", "angle_units", "angles"}
_VALUES_KEYS = {"values", "value"}
_BRDF_COS = {"brdfcos", "brdfcostheta", "brdfcosthetao", "brdfcosthetar", "brdfcosthetas", "brdfxcos"}
_DESCRIPTION_KEYS = ("description", "sample_name", "sample", "name")


@dataclass
class _Parsed:
    meta: dict[str, str] = field(default_factory=dict)
    meta_lines: dict[str, int] = field(default_factory=dict)  # lower-case key -> last line
    header_line: int = 0
    names: list[str] = field(default_factory=list)
    delimiter: str = ","
    rows: list[list[str]] = field(default_factory=list)
    row_lines: list[int] = field(default_factory=list)


def _first_header_line(text: str) -> str | None:
    for line in split_lines(text):
        if line.strip() and not line.lstrip().startswith("#"):
            return line
    return None


def sniff(head: bytes) -> bool:
    """A header row (after any '#' lines) that names theta and phi columns, delimited."""
    text = sniff_text(head)
    if text is None:
        return False
    line = _first_header_line(text)
    if line is None or line.lstrip().upper().startswith("VARS"):
        return False
    delim = _pick_delimiter(line)
    if delim is None:
        return False
    roles = {p[0] for p in map(parse_angle_name, _split(line, delim)) if p}
    return len(roles) == 4


def _pick_delimiter(header: str) -> str | None:
    return next((d for d in DELIMITERS if d in header), None)


def _split(line: str, delim: str) -> list[str]:
    fields = [f.strip().strip('"').strip("'").strip() for f in line.split(delim)]
    if len(fields) > 1 and fields[-1] == "":
        fields.pop()  # tolerate one trailing delimiter
    return fields


def _add_comment(p: _Parsed, line: str, n: int) -> None:
    # str.partition, not a regex: nested quantifiers over a long comment take cubic time
    key, sep, value = line.strip()[1:].partition(":")
    key, value = key.strip(), value.strip()
    if not sep or not key:
        return  # a free-text comment
    p.meta[key] = f"{p.meta[key]}\n{value}" if key in p.meta else value
    p.meta_lines[key.lower()] = n


def _parse_lines(text: str, source: str, delimiter: str | None) -> _Parsed:
    p = _Parsed()
    for n, line in enumerate(split_lines(text), start=1):
        if not line.strip():
            continue
        if line.lstrip().startswith("#"):
            _add_comment(p, line, n)
        elif not p.header_line:
            delim = delimiter or _pick_delimiter(line)
            if delim is None:
                raise FormatError(source, f"line {n}", "no delimiter in the header row; expected column "
                                  "names separated by commas, tabs or semicolons")
            p.header_line, p.delimiter, p.names = n, delim, _split(line, delim)
        else:
            p.rows.append(_split(line, p.delimiter))
            p.row_lines.append(n)
    if not p.header_line:
        raise FormatError(source, None, "no header row; expected e.g. theta_i,phi_i,theta_o,phi_o,R,G,B")
    if not p.rows:
        raise FormatError(source, None, "no data rows after the header")
    return p


def _meta_value(p: _Parsed, keys: set[str]) -> tuple[str, int] | None:
    """(value, line) of the last comment whose lower-case key is in keys."""
    found = [(k, v) for k, v in p.meta.items() if k.lower() in keys]
    if not found:
        return None
    key, value = found[-1]
    return value.split("\n")[-1], p.meta_lines[key.lower()]


def _stated_unit(p: _Parsed, name_unit: str | None, option: str | None, source: str) -> str | None:
    if option:
        return option
    comment = _meta_value(p, _UNIT_KEYS)
    comment_unit = None
    if comment is not None:
        comment_unit = unit_in_text(comment[0])
        if comment_unit is None:
            raise FormatError(source, f"line {comment[1]}", f"angle unit {comment[0]!r} not understood; "
                              "expected degrees or radians")
        if name_unit and comment_unit != name_unit:
            raise FormatError(source, f"line {p.header_line}", f"column names say {name_unit} but the "
                              f"comment on line {comment[1]} says {comment_unit}")
    return name_unit or comment_unit


def _brdf_cos(p: _Parsed, source: str) -> bool:
    """Does a '# values:' comment say the values are BRDF * cos(theta_o)?"""
    found = _meta_value(p, _VALUES_KEYS)
    if found is None:
        return False
    word = re.sub(r"[^a-z]", "", found[0].lower())
    if word in _BRDF_COS:
        return True
    if word == "brdf":
        return False
    raise FormatError(source, f"line {found[1]}", f"values {found[0]!r} not understood; "
                      "expected brdf or brdf_cos")


def _description(meta: dict[str, str]) -> str:
    lower = {k.lower(): v for k, v in meta.items()}
    return next((lower[k].split("\n")[0] for k in _DESCRIPTION_KEYS if k in lower), "")


def read(data: bytes, source: str, **options: object) -> Measurement:
    """Parse a goniometer CSV/TSV export (see the module docstring).

    Options: ``angle_unit`` ('degrees'/'radians'/'auto'), ``delimiter`` (one character).
    """
    check_options(options, {"angle_unit", "delimiter"}, source)
    option_unit = check_angle_unit_option(options.get("angle_unit"), source)
    delimiter = options.get("delimiter")
    if delimiter is not None and (not isinstance(delimiter, str) or len(delimiter) != 1):
        raise BrdfdbError(f"{source}: delimiter must be one character, not {delimiter!r}")
    p = _parse_lines(decode_text(data, source, "CSV"), source, delimiter)
    plan = plan_columns(p.names, source, f"line {p.header_line} (header)")
    table = parse_number_rows(p.rows, p.row_lines, p.names, source)
    raw_angles = table[:, plan.angle_cols]
    unit = _stated_unit(p, plan.unit, option_unit, source)
    stated = unit is not None
    if unit is None:
        unit = decide_angle_unit(raw_angles[:, [0, 2]], raw_angles[:, [1, 3]], source)
    angles = angles_in_radians(raw_angles, unit, p.row_lines, column_labels(plan, p.names), source)
    raw = table[:, plan.channel_cols]
    semantics = BRDF
    if _brdf_cos(p, source):
        cos_o = np.cos(angles[:, 2])[:, None]
        # f*cos at theta_o = 90 deg carries no BRDF information: NaN -> masked
        raw = np.divide(raw, cos_o, out=np.full_like(raw, np.nan), where=cos_o > COS_EPSILON)
        semantics = BRDF_COS_CONVERTED
    values, valid, n_masked = masked_values(raw)
    meta = dict(p.meta)
    meta[MASKED_COUNT_KEY] = str(n_masked)
    return Measurement(
        name=Path(source).stem, angles=angles, values=values, valid=valid, channels=plan.channels,
        source=SourceInfo(file_name=Path(source).name, format=FORMAT, angle_unit=unit,
                          angle_unit_stated=stated, value_semantics=semantics),
        metadata=meta, description=_description(p.meta),
    )


# ---------------------------------------------------------------------------------------------
# Writer

_REGENERATED = _UNIT_KEYS | _VALUES_KEYS


def _comment_lines(m: Measurement) -> list[str]:
    lines = []
    for key, value in m.metadata.items():
        if key.startswith("brdfdb.") or key.lower() in _REGENERATED:
            continue
        token = key.replace(":", "_").replace("\n", " ").strip() or "key"
        lines += [f"# {token}: {v}".rstrip() for v in value.split("\n")]
    if m.description and not any(k.lower() in _DESCRIPTION_KEYS for k in m.metadata):
        lines.append(f"# description: {m.description.splitlines()[0]}")
    return lines


def _channel_names(m: Measurement) -> list[str]:
    ch = m.channels
    if ch.wavelengths_nm is not None:
        return [f"{w:g}nm" for w in ch.wavelengths_nm]
    bad = [n for n in ch.names if not n or "," in n or n.startswith("#")]
    if bad:
        raise BrdfdbError(f"{m.name}: cannot write channel name {bad[0]!r} to CSV")
    return list(ch.names)


def write(m: Measurement, degrees: bool = True) -> bytes:
    """CSV text of a measurement in the format :func:`read` takes (comma-separated).

    Angles in degrees (``theta_i_deg``...) or radians (``theta_i_rad``...); numbers written with
    repr, the shortest text that reads back to the same float64, so values (and radian angles)
    round-trip bit for bit; degrees come back within an ulp or two of the radian angles. Invalid
    entries are written as ``nan``.
    """
    suffix = "deg" if degrees else "rad"
    names = [f"{r}_{suffix}" for r in ("theta_i", "phi_i", "theta_o", "phi_o")] + _channel_names(m)
    lines = _comment_lines(m)
    lines += [f"# units: {'degrees' if degrees else 'radians'}", "# values: brdf", ",".join(names)]
    angles = np.degrees(m.angles) if degrees else m.angles
    table = np.concatenate([angles, np.where(m.valid, m.values, np.nan)], axis=1)
    lines += [",".join(map(repr, row)) for row in table.tolist()]
    return ("\n".join(lines) + "\n").encode("utf-8")
