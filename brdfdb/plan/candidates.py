"""The direction pairs an instrument can reach: a dense hemisphere grid, or the lab's own list.

Angles follow DESIGN.md (radians inside, theta from +z, phi from +x). Isotropic models depend on
phi_o - phi_i only, so the default grid holds phi_i = 0 and steps phi_o over [0, 180] degrees
(the other half is the mirror image, bilateral symmetry); a ``--reachable`` file is taken as the
instrument gives it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from brdfdb.defaults import MAX_THETA_DEG
from brdfdb.errors import BrdfdbError, FormatError
from brdfdb.geometry import above_horizon, angles_to_directions
from brdfdb.io.table import (
    ANGLE_ROLES,
    angles_in_radians,
    decide_angle_unit,
    parse_angle_name,
    parse_number_rows,
    unit_in_text,
)
from brdfdb.io.text import iter_lines, text_encoding
from brdfdb.safemath import FloatArray

#: Default limits of the candidate grid (degrees): up to the fitter's angle cut
#: (brdfdb.defaults.MAX_THETA_DEG), and a goniometer's grid is rarely finer than 5 degrees.
DEFAULT_THETA_STEP_DEG = 5.0
DEFAULT_PHI_STEP_DEG = 10.0
DEFAULT_MIN_SEPARATION_DEG = 0.0
#: Most candidate pairs: the Jacobian at every posterior draw is held in memory
#: (draws x candidates x channels x parameters floats).
MAX_CANDIDATES = 200_000
#: Delimiters tried on the header row, as the goniometer CSV reader does.
_DELIMITERS = ("\t", ";", ",")


@dataclass(frozen=True)
class Candidates:
    """N direction pairs: ``angles`` (N, 4) radians [theta_i, phi_i, theta_o, phi_o]; where from."""

    angles: FloatArray
    source: str

    @property
    def n(self) -> int:
        return int(self.angles.shape[0])

    def directions(self) -> tuple[FloatArray, FloatArray]:
        return angles_to_directions(self.angles)

    def take(self, rows: np.ndarray) -> Candidates:
        return Candidates(self.angles[rows], self.source)


def hemisphere_grid(theta_max_deg: float = MAX_THETA_DEG, phi_step_deg: float = DEFAULT_PHI_STEP_DEG,
                    min_separation_deg: float = DEFAULT_MIN_SEPARATION_DEG,
                    theta_step_deg: float = DEFAULT_THETA_STEP_DEG) -> Candidates:
    """theta_i, theta_o every ``theta_step_deg`` up to ``theta_max_deg``, phi_i = 0 and phi_o every
    ``phi_step_deg`` in [0, 180]; pairs whose wi and wo are closer than ``min_separation_deg`` (a
    detector that would shadow the source) are left out, and so are repeats of one pair (at
    theta_o = 0 every phi_o is the same direction)."""
    _check_limits(theta_max_deg, phi_step_deg, min_separation_deg, theta_step_deg)
    th = np.arange(0.0, theta_max_deg + 1e-9, theta_step_deg)
    ph = np.arange(0.0, 180.0 + 1e-9, phi_step_deg)
    ti, to, po = np.meshgrid(th, th, ph, indexing="ij")
    po = np.where(to == 0.0, 0.0, po)  # one direction at the pole
    deg = np.column_stack([ti.ravel(), np.zeros(ti.size), to.ravel(), po.ravel()])
    deg = np.unique(deg, axis=0)
    return limit_separation(Candidates(np.radians(deg), "hemisphere grid"), min_separation_deg)


def _check_limits(theta_max: float, phi_step: float, min_sep: float, theta_step: float) -> None:
    if not (0.0 < theta_max < 90.0):
        raise BrdfdbError(f"--theta-max {theta_max:g}: expected a polar angle above 0 and below 90 degrees "
                          "(directions at or below the horizon carry no reflectance)")
    for flag, v in (("--phi-step", phi_step), ("--theta-step", theta_step)):
        if not (0.0 < v <= 180.0):
            raise BrdfdbError(f"{flag} {v:g}: expected a step above 0 and at most 180 degrees")
    if not (0.0 <= min_sep < 180.0):
        raise BrdfdbError(f"--min-separation {min_sep:g}: expected an angle from 0 to below 180 degrees")


def limit_separation(c: Candidates, min_separation_deg: float) -> Candidates:
    """The pairs whose wi and wo are at least ``min_separation_deg`` apart."""
    if min_separation_deg <= 0.0:
        return c
    wi, wo = c.directions()
    cos = np.clip(np.einsum("ij,ij->i", wi, wo), -1.0, 1.0)
    return c.take(np.flatnonzero(np.degrees(np.arccos(cos)) >= min_separation_deg - 1e-9))


def limit_theta(c: Candidates, theta_max_deg: float) -> Candidates:
    """The pairs with theta_i and theta_o at most ``theta_max_deg``."""
    lim = np.radians(theta_max_deg) + 1e-12
    return c.take(np.flatnonzero((c.angles[:, 0] <= lim) & (c.angles[:, 2] <= lim)))


def read_reachable(path: Path, data: bytes) -> Candidates:
    """The direction pairs of a CSV file: a header naming theta_i, phi_i, theta_o, phi_o (the
    goniometer CSV spellings; a unit in the names, a ``# units:`` comment, or decided from the
    values), one pair per row; other columns (values) are ignored. Refused: no rows, or a pair
    outside the hemisphere (theta above 90 degrees), naming the line."""
    source = str(path)
    encoding = text_encoding(data, source, "CSV")
    header, rows, lines, unit = _table(data, encoding, source)
    roles = [parse_angle_name(h) for h in header]
    cols = {}
    for j, r in enumerate(roles):
        if r is not None:
            cols.setdefault(r[0], j)
            unit = unit or r[1]
    missing = [r for r in ANGLE_ROLES if r not in cols]
    if missing:
        raise FormatError(source, f"line {lines[0] - 1 if lines else 1} (header)",
                          f"no {', '.join(missing)} column; expected theta_i, phi_i, theta_o, phi_o")
    if not rows:
        raise FormatError(source, None, "no direction pairs after the header: the reachable set is empty")
    if len(rows) > MAX_CANDIDATES:
        raise FormatError(source, f"line {lines[MAX_CANDIDATES]}", f"more than {MAX_CANDIDATES:,} direction "
                          "pairs; give a coarser reachable set")
    table = parse_number_rows(rows, lines, header, source)
    raw = table[:, [cols[r] for r in ANGLE_ROLES]].copy()
    unit = unit or decide_angle_unit(raw[:, [0, 2]], raw[:, [1, 3]], source)
    names = [header[cols[r]] for r in ANGLE_ROLES]
    labels = [f"column {cols[r] + 1} ({n})" for r, n in zip(ANGLE_ROLES, names, strict=True)]
    angles = angles_in_radians(raw, unit, lines, labels, source)
    wi, wo = angles_to_directions(angles)
    above = above_horizon(wi, wo)
    if not above.any():
        raise FormatError(source, f"line {lines[0]}", "every direction pair is at or below the horizon "
                          "(theta 90 degrees): no reachable direction above the surface")
    return Candidates(angles[above], source)


def _table(data: bytes, encoding: str,
           source: str) -> tuple[list[str], list[list[str]], list[int], str | None]:
    """(header, data rows, their line numbers, unit from a ``# units:`` comment)."""
    header: list[str] | None = None
    delim = ","
    rows: list[list[str]] = []
    lines: list[int] = []
    unit = None
    for n, line in iter_lines(data, encoding):
        text = line.strip()
        if not text:
            continue
        if text.startswith("#"):
            key, sep, value = text[1:].partition(":")
            if sep and key.strip().lower() in ("units", "unit", "angle_unit", "angle_units", "angles"):
                unit = unit_in_text(value)
            continue
        if header is None:
            delim = next((d for d in _DELIMITERS if d in text), ",")
            header = [f.strip().strip('"') for f in text.split(delim)]
            continue
        fields = [f.strip() for f in text.split(delim)]
        if len(fields) > len(header) and fields[-1] == "":
            fields.pop()
        rows.append(fields)
        lines.append(n)
    if header is None:
        raise FormatError(source, None, "no header row: the reachable set is empty; expected e.g. "
                          "theta_i,phi_i,theta_o,phi_o")
    return header, rows, lines, unit
