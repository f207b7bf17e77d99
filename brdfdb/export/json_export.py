"""JSON export: every parameter with its unit, the fit's intervals, model, metric, errors, provenance.

The ``lobe`` block is the renderer-neutral material (Walter 2007 form, see
:mod:`brdfdb.export.lobe`); ``fit`` is the stored record it came from, with the posterior
percentiles of every parameter (``estimates``) when the fit sampled them.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

from brdfdb.export.files import write_text
from brdfdb.export.lobe import Lobe
from brdfdb.export.material import ExportMaterial
from brdfdb.export.targets import Target

#: Format identifier of the file.
SCHEMA = "brdfdb-export/1"

UNITS: dict[str, str] = {
    "kd": "1 (diffuse albedo; f_d = kd / pi sr^-1)", "ks": "1 (specular weight)",
    "alpha": "1 (Beckmann RMS slope m, or GGX alpha; alpha_u, along the u axis, when alpha_v is set)",
    "alpha_v": "1 (roughness along the v axis; null: isotropic)",
    "rotation": "rad (the u axis's angle from the tangent +x, counter-clockwise about the normal)",
    "eta": "1 (real part of the index)",
    "k": "1 (extinction coefficient)", "ior": "1 (int_ior / ext_ior)",
    "f0": "1 (reflectance at normal incidence)",
    "error": "sr^-1 (RMS of (f - f_measured) cos(theta_i))", "source_error": "sr^-1", "data_rms": "sr^-1",
}


#: What the stated error evaluates: the lobe as written.
REFERENCE = "the renderer-neutral lobe as written (brdfdb's walter2007 / heitz2014 / lambert1760 models)"


def realise(lobe: Lobe) -> tuple[Lobe, list[str], list[str]]:
    return replace(lobe, masking="separable"), [], []


def own(lobe: Lobe) -> list[tuple[Lobe, list[str]]]:
    return [(lobe, [])]


def form_note(lobe: Lobe) -> str:
    return ("written as the renderer-neutral lobe (walter2007/heitz2014/lambert1760 parameters); its error "
            "is evaluated from exactly these parameters")


def to_json(mat: ExportMaterial) -> dict[str, Any]:
    return {"schema": SCHEMA, "summary": mat.summary_lines(), "units": UNITS, **mat.to_dict()}


def write(mat: ExportMaterial, path: Path) -> list[Path]:
    return [write_text(path, json.dumps(to_json(mat), indent=2, allow_nan=False, default=str) + "\n")]


#: No ``space``: the lobe is written as it is, so there is nothing to fit.
TARGET = Target(
    name="json", title="JSON", suffixes=(".json",), distributions=("beckmann", "ggx"), pbr=False,
    reference=REFERENCE, realise=realise, own=own, form_note=form_note, write=write, anisotropic=True)
