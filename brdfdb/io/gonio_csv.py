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
  decided from the values (:func:`brdfdb.io.table.decide_angle_unit`) and recorded as not stated.
- Value columns: wavelengths (``550nm``, ``550 nm``, ``550``) -> spectral; ``R,G,B`` or
  ``red,green,blue`` -> linear RGB; other names -> named channels.
- ``# values:`` ``brdf`` (the default) or ``brdf_cos`` (also ``brdf*cos``, ``brdf·cos``,
  ``brdf cos(theta_o)``); cos(theta_o) = 0 rows cannot be converted and are masked.
- Delimiter: tab if the header row has one, else semicolon, else comma (or the ``delimiter``
  option). ``#`` lines anywhere are comments; blank lines are skipped.

Negative, NaN and infinite values are invalid (masked), counted in ``brdfdb.masked_count``.

Columns named ``predicted_<channel>``, ``predicted_sd_<channel>`` or ``noise_sd_<channel>`` are
annotations, not channels: ``brdfdb plan`` writes them next to the value columns the lab fills
(:mod:`brdfdb.plan.plan_csv`); they must hold numbers and are otherwise left out.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass, field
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
    parse_angle_name,
    plan_columns,
    unit_in_text,
)
from brdfdb.io.text import as_utf8, check_text_head, iter_lines, sniff_text, text_encoding
from brdfdb.measurement import BRDF, BRDF_COS_CONVERTED, Measurement, SourceInfo, band_name
from brdfdb.safemath import COS_EPSILON
from brdfdb.sanitize import shorten

FORMAT = "csv"
EXTENSIONS = (".csv", ".tsv", ".txt")

DELIMITERS = ("\t", ";", ",")
_UNIT_KEYS = {"units", "unit", "angle_unit", "angle_units", "angles"}
_VALUES_KEYS = {"values", "value"}
_BRDF_COS = {"brdfcos", "brdfcostheta", "brdfcosthetao", "brdfcosthetar", "brdfcosthetas", "brdfxcos"}
_DESCRIPTION_KEYS = ("description", "sample_name", "sample", "name")
#: Column names that annotate a row (a plan's predictions) rather than hold a channel.
ANNOTATION_COLUMN = re.compile(r"^(predicted_sd|predicted|noise_sd)[_ ]", re.IGNORECASE)


@dataclass
class _Parsed:
    meta: dict[str, str] = field(default_factory=dict)
    meta_lines: dict[str, int] = field(default_factory=dict)  # lower-case key -> last line
    header_line: int = 0
    names: list[str] = field(default_factory=list)
    delimiter: str = ","
    n_rows: int = 0


def _first_header_line(text: str) -> str | None:
    for line in text.splitlines():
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


#: A text format: the opener scans the whole file for NUL bytes before reading it.
TEXT = "CSV"


def check_head(head: bytes, size: int, source: str) -> None:
    """Refuse binary data from the file's first bytes, before the rest is read."""
    check_text_head(head, source, "CSV")


def _pick_delimiter(header: str) -> str | None:
    return next((d for d in DELIMITERS if d in header), None)


def _split(line: str, delim: str) -> list[str]:
    if '"' in line or "'" in line:
        fields = [f.strip().strip('"').strip("'").strip() for f in line.split(delim)]
    else:  # the same fields, a quarter of the calls (this runs once per field of the file)
        fields = [f.strip() for f in line.split(delim)]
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


def _scan_lines(data: bytes, encoding: str, source: str, delimiter: str | None,
                max_samples: int) -> _Parsed:
    """First pass: comments, the header row, and the data rows counted (not parsed)."""
    p = _Parsed()
    for n, line in iter_lines(data, encoding):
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
            p.n_rows += 1
            if p.n_rows > max_samples:
                raise FormatError(source, f"line {n}", f"more than {max_samples:,} data rows, the "
                                  "limit of samples; pass --max-samples to raise it")
    if not p.header_line:
        raise FormatError(source, None, "no header row; expected e.g. theta_i,phi_i,theta_o,phi_o,R,G,B")
    if not p.n_rows:
        raise FormatError(source, None, "no data rows after the header")
    return p


def _data_rows(data: bytes, encoding: str, p: _Parsed) -> Iterator[tuple[int, list[str]]]:
    """Second pass: (line, fields) of every data row (the rows :func:`_scan_lines` counted)."""
    for n, line in iter_lines(data, encoding):
        if n > p.header_line and line.strip() and not line.lstrip().startswith("#"):
            yield n, _split(line, p.delimiter)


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
            shown = shorten(repr(comment[0]), QUOTE_CHARS)
            raise FormatError(source, f"line {comment[1]}", f"angle unit {shown} not understood; "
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
    shown = shorten(repr(found[0]), QUOTE_CHARS)
    raise FormatError(source, f"line {found[1]}", f"values {shown} not understood; expected brdf or brdf_cos")


def _description(meta: dict[str, str]) -> str:
    lower = {k.lower(): v for k, v in meta.items()}
    return next((lower[k].split("\n")[0] for k in _DESCRIPTION_KEYS if k in lower), "")


def _plan_without_annotations(names: list[str], source: str, where: str) -> ColumnPlan:
    """The column plan of the columns that are not annotations, in indices of all columns."""
    keep = [j for j, n in enumerate(names) if not ANNOTATION_COLUMN.match(n.strip())]
    sub = plan_columns([names[j] for j in keep], source, where)
    return ColumnPlan([keep[j] for j in sub.angle_cols], [keep[j] for j in sub.channel_cols], sub.channels,
                      sub.unit)


def read(data: bytes, source: str, **options: object) -> Measurement:
    """Parse a goniometer CSV/TSV export (see the module docstring).

    Options: ``angle_unit`` ('degrees'/'radians'/'auto'), ``delimiter`` (one character),
    ``max_samples`` (:mod:`brdfdb.io.limits`; the rows are counted against it before any array
    is made).
    """
    check_options(options, {"angle_unit", "delimiter", "max_samples"}, source)
    option_unit = check_angle_unit_option(options.get("angle_unit"), source)
    max_samples = check_max_samples(options.get("max_samples"), source)
    delimiter = options.get("delimiter")
    if delimiter is not None and (not isinstance(delimiter, str) or len(delimiter) != 1):
        raise BrdfdbError(f"{source}: delimiter must be one character, not {delimiter!r}")
    data = as_utf8(data, source, "CSV")
    encoding = text_encoding(data, source, "CSV")
    p = _scan_lines(data, encoding, source, delimiter, max_samples)
    where = f"line {p.header_line} (header)"
    plan = _plan_without_annotations(p.names, source, where)
    check_samples(p.n_rows, len(plan.channels), max_samples, source, where)
    def rows() -> Iterator[tuple[int, list[str]]]:
        return _data_rows(data, encoding, p)

    raw_angles, raw = fill_table(rows(), p.n_rows, p.names, plan, source)
    row_lines = RowLines(rows)
    unit = _stated_unit(p, plan.unit, option_unit, source)
    stated = unit is not None
    if unit is None:
        unit = decide_angle_unit(raw_angles[:, [0, 2]], raw_angles[:, [1, 3]], source)
    angles = angles_in_radians(raw_angles, unit, row_lines, column_labels(plan, p.names), source)
    del raw_angles
    semantics = BRDF
    if _brdf_cos(p, source):
        cos_o = np.cos(angles[:, 2])[:, None]
        # f*cos at theta_o = 90 deg carries no BRDF information: NaN -> masked (in place: no copy)
        with np.errstate(invalid="ignore", divide="ignore"):
            np.divide(raw, cos_o, out=raw, where=cos_o > COS_EPSILON)
        raw[np.broadcast_to(cos_o <= COS_EPSILON, raw.shape)] = np.nan
        semantics = BRDF_COS_CONVERTED
    values, valid, n_masked = mask_in_place(raw)
    meta = dict(p.meta)
    meta[MASKED_COUNT_KEY] = str(n_masked)
    isotropic, basis = isotropy.decide(angles, values, valid)
    return Measurement(
        name=Path(source).stem, angles=angles, values=values, valid=valid, channels=plan.channels,
        source=SourceInfo(file_name=Path(source).name, format=FORMAT, angle_unit=unit,
                          angle_unit_stated=stated, value_semantics=semantics),
        metadata=meta, description=_description(p.meta), isotropic=isotropic, isotropy_basis=basis,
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
        return [band_name(w) for w in ch.wavelengths_nm]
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
