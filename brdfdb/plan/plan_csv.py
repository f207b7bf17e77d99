"""A plan as a goniometer CSV (the format :mod:`brdfdb.io.gonio_csv` reads), and a filled one
read back as a batch of samples for ``brdfdb ingest FILE --into NAME``.

The plan file holds, per row, the direction pair (degrees), one empty value column per channel
of the stored measurement (written ``nan``; the lab writes the measured BRDF there, sr^-1) and,
per fitted channel, ``predicted_<ch>`` (posterior mean of the model), ``predicted_sd_<ch>`` (its
posterior sd: how unsure the model is there) and ``noise_sd_<ch>`` (the sd of one measurement
under the fit's noise model). The reader sets those three aside (they are annotations), and
the ``# plan_...`` comments become the batch's provenance. When the fitted channels are not the
value columns (a spectral measurement fitted in RGB, or a few of its bands), a ``# plan_columns``
comment says what each kind of column holds.
"""

from __future__ import annotations

from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from brdfdb.errors import BrdfdbError, FormatError
from brdfdb.io import gonio_csv
from brdfdb.measurement import Measurement
from brdfdb.plan.planner import Plan

#: Comment keys of a plan file (kept as the batch's provenance when it is ingested).
PLAN_KEYS = ("plan_material", "plan_fit", "plan_model", "plan_objective", "plan_created", "plan_note",
             "plan_columns")


def write_plan(plan: Plan, m: Measurement, material: str, rows: np.ndarray | None = None) -> bytes:
    """CSV text of the chosen pairs (or of ``rows`` of the candidates, e.g. the whole map)."""
    value_names = gonio_csv._channel_names(m)
    fit = plan.post.record
    chans = [_column_safe(c) for c in plan.post.channels]
    head = [f"{r}_deg" for r in ("theta_i", "phi_i", "theta_o", "phi_o")] + value_names
    head += [f"{kind}_{c}" for c in chans for kind in ("predicted", "predicted_sd", "noise_sd")]
    material = _one_line(material)
    lines = [
        f"# plan_material: {material}",
        f"# plan_fit: {fit.get('id')} ({fit.get('model')}, metric {fit.get('metric')}, "
        f"channels {','.join(chans)})",
        f"# plan_model: {fit.get('model')}",
        f"# plan_objective: {plan.objective}",
        f"# plan_created: {datetime.now(timezone.utc).isoformat(timespec='seconds')}",
        f"# plan_note: write the measured BRDF (sr^-1) in {','.join(value_names)}, then run brdfdb ingest "
        f"FILE --into {material}; predicted_* are the model's posterior mean and sd, noise_sd_* one "
        "measurement's noise",
        *([f"# plan_columns: {note}"] if (note := columns_note(m, plan.post.channels, value_names)) else []),
        "# units: degrees", "# values: brdf", ",".join(head)]
    if rows is None:
        angles, mean, sd, noise = plan.chosen.angles, plan.predicted, plan.predicted_sd, plan.noise_sd
    else:
        from brdfdb.plan.planner import noise_sd_of_f, predictions

        sub = plan.candidates.take(rows)
        wi, wo = sub.directions()
        angles = sub.angles
        mean, sd = predictions(plan.post, wi, wo)
        noise = noise_sd_of_f(plan.post, mean, wi[:, 2])
    deg = np.degrees(angles)
    for k in range(deg.shape[0]):
        ann = np.column_stack([mean[k], sd[k], noise[k]]).ravel()
        fields = [_num(v) for v in deg[k]] + ["nan"] * len(value_names) + [_num(v) for v in ann]
        lines.append(",".join(fields))
    return ("\n".join(lines) + "\n").encode("utf-8")


def columns_note(m: Measurement, fitted: tuple[str, ...], value_names: list[str]) -> str | None:
    """What the value columns and the predicted_* columns are, when they are not the same channels
    (None when they are). A spectral measurement fitted in colour is predicted in the fit's RGB,
    which is a linear image of the bands (:func:`brdfdb.spectral.to_rgb`) and has no inverse: the
    bands cannot be predicted from an RGB model, so the file says how to compare instead."""
    if list(fitted) == list(value_names):
        return None
    values = ",".join(value_names)
    preds = ",".join(_column_safe(c) for c in fitted)
    if m.channels.kind == "spectral" and set(fitted) == {"R", "G", "B"}:
        from brdfdb.spectral import DEFAULT_ILLUMINANT, DEFAULT_SPACE, OBSERVER

        return (f"the value columns {values} are the measurement's bands (sr^-1, what the lab writes); "
                f"predicted_*/noise_sd_* are in the fit's channels {preds}, linear {DEFAULT_SPACE} made from "
                f"the bands ({OBSERVER}, illuminant {DEFAULT_ILLUMINANT}, colour-science), not bands: "
                "compare them with the measured bands converted the same way")
    missing = [v for v in value_names if v not in fitted]
    return (f"the value columns {values} are the measurement's channels (what the lab writes); predicted_*/"
            f"noise_sd_* are given for the fitted channels {preds} only" + (
                f", none for {','.join(missing)}" if missing else ""))


def _one_line(text: str) -> str:
    """Text for a comment line: line breaks and other control characters become spaces (a name
    with a line break must not end the comment and start a data row)."""
    return " ".join("".join(ch if ch.isprintable() else " " for ch in str(text)).split())


def _column_safe(name: str) -> str:
    """A fitted channel's name for a column header: no delimiter, quote or comment mark in it."""
    return "".join(ch if ch.isalnum() or ch in "._-" else "_" for ch in _one_line(name)) or "channel"


def _num(v: float) -> str:
    """Short decimal text that reads back to within 1e-12 relative (angles: exact at 0.1 deg)."""
    return f"{float(v):.12g}"


def read_batch(path: Path, target: Measurement, **options: object) -> Measurement:
    """A filled plan (or any goniometer CSV) as samples to append to ``target``.

    Refused, one line naming the file and place: another format, channels that are not the
    target's, a row with no measured value in any channel (fill it, or delete the rows not
    measured), a target on a regular grid (its samples carry solid-angle weights that scattered
    samples cannot share).
    """
    from brdfdb import io as bio

    if target.grid != "scattered" or target.weights is not None:
        raise BrdfdbError(f"{target.name}: is on the {target.grid} grid; samples can be appended only to a "
                          "measurement of scattered direction pairs (ASTM, goniometer CSV)")
    batch = bio.read_measurement(path, "csv", **options)
    source = str(path)
    if batch.channels != target.channels:
        raise FormatError(source, "the header", f"channels {batch.channels.describe()} are not those of "
                          f"{target.name} ({target.channels.describe()}); the value columns must be "
                          f"{','.join(gonio_csv._channel_names(target))}")
    empty = ~batch.valid.any(axis=1)
    if empty.any():
        line = _data_line(batch.source.data or b"", int(np.argmax(empty)))
        cols = ",".join(gonio_csv._channel_names(target))
        raise FormatError(source, f"line {line}", f"no measured value in {cols} ({int(empty.sum())} such "
                          "rows); fill in what was measured, or delete the rows not measured")
    return batch


def _data_line(data: bytes, row: int) -> int:
    """Line number (from 1) of data row ``row`` of a CSV file (after comments and the header)."""
    seen_header = False
    k = 0
    for n, line in enumerate(data.decode("utf-8", "replace").splitlines(), start=1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        if not seen_header:
            seen_header = True
            continue
        if k == row:
            return n
        k += 1
    return 0


def provenance(batch: Measurement) -> dict[str, str]:
    """The batch file's ``# key: value`` comments (the plan's, and the lab's own)."""
    return {k: v for k, v in batch.metadata.items() if not k.startswith("brdfdb.")}
